#pragma once
/// @file
/// Reading case files (formats.md sections 1 and 2; docs/formats.md).
///
/// The reader is strict: an unknown key anywhere, a value of the wrong type or size, a
/// non-finite number or a missing required key is an error, and so is everything
/// Validate(const Case&) rejects. Errors are cdpm::Error with the message
/// "FILE:LINE: key 'PATH': expected ..., found ...", where PATH names the key as it is
/// nested in the file, with 0-based list indices: "cables[1].anchor",
/// "cable_types.steel.EA", "effects.length_offset.L3", "drive.sine[0].cable".
///
/// Choices the format leaves to the project:
///  - end_effector.inertia with 6 values is [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], the entries of the
///    inertia matrix (I(0,1) = Ixy); it is required for a rigid_body and must be absent for a
///    point_mass, whose cables' `attachment` must be absent too (or [0, 0, 0]).
///  - pose, pose_offset, velocity and waypoint poses have 6 values for a rigid_body, 3 for a
///    point_mass.
///  - cables[j].name defaults to "c<j+1>"; cables[j].nodes to discretization.nodes.
///  - drive holds exactly one of `lengths`, `pose_path`, `sine`. `sine` is a list of
///    {cable: NAME, amplitude: m, frequency: Hz, phase: rad (optional, 0)}, one term per cable:
///    L_j(t) = L_j(0) + amplitude sin(2 pi frequency t + phase). pose_path.statics defaults to
///    catenary.
///  - effects.pulley.axis and workspace.criteria.stiffness_direction are normalised.
///  - workspace.region: type box {center, size}, sphere {center, radius, surface?},
///    crown {center, radius, z_range, surface?}, cylinder {center, radius, z_range}; keys that
///    the type does not use are errors. workspace.orientation is `fixed` or a map of
///    [min, max] ranges (rad) for any of alpha, beta, gamma (an angle left out stays at the
///    case pose's value). workspace.sampling is random | sobol | halton | grid.
///  - workspace.cable_model is one name or a list of straight, straight_payload, parabolic,
///    catenary (evaluated side by side by cdpm_workspace). workspace.layout is
///    {type: towers, count, diameter, height, phase?, center?} (TowerLayout; the cables'
///    anchors must equal the ones it generates). workspace.sweep maps diameter, height,
///    cable_diameter, mass to a list of values or {from, to, steps} (SweepAxis).

#include <string>

#include "cdpm/model/case.hpp"

namespace cdpm {

/// Read and validate the case file at `path`. Relative paths inside it (drive.lengths)
/// are resolved against the directory of `path`; messages name `path` as given.
/// @throws cdpm::Error (file, 1-based line, key path, expected, found) for any bad input,
///   including a file that cannot be read or is not valid YAML.
Case LoadCase(const std::string& path);

/// Parse and validate case-file text. `path_for_messages` names the text in errors and is
/// stored in Case::path; relative paths inside it are resolved against `base_dir`.
/// @throws cdpm::Error as LoadCase.
Case ParseCase(const std::string& yaml_text, const std::string& path_for_messages,
               const std::string& base_dir);

}  // namespace cdpm

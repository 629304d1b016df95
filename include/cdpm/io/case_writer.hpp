#pragma once
/// @file
/// Writes a case file with candidate corrections applied (cdpm_compare --write-case). Each
/// change is applied to the case read from `original_path` exactly as the candidate of that name
/// applies it (ApplyChange of cdpm/model/effect_registry.hpp: an effect's parameter set case-wide,
/// clearing that effect's per-type overrides; or a parameter correction); then `effects` and every
/// `cable_types.NAME.effects` are written from the fitted model, and the parameters a correction
/// changed (EA, rho, mass, inertia, end_effector.com, anchors, initial_state.pose_offset). Reading the file
/// back gives the fitted model. The rest of the original YAML is kept (not its comments); a header comment
/// says what was changed; relative drive.lengths paths are made absolute. Written atomically.

#include <string>
#include <vector>

namespace cdpm {

struct CaseChange {
  std::string name;       ///< effect key or parameter name (see compare/static_compare.hpp)
  std::string parameter;  ///< effect parameter, or relative_change / offset
  double value = 0.0;
};

/// @throws cdpm::Error if the original cannot be read, a change names no effect or correction
/// (or no parameter of it), or the output cannot be written.
void WriteCaseWithChanges(const std::string& original_path, const std::vector<CaseChange>& changes,
                          const std::string& out_path);

}  // namespace cdpm

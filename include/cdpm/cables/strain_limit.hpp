#pragma once
/// @file
/// The one strain criterion of every tool (cdpm_static, cdpm_workspace, cdpm_dyn): a cable whose
/// strain T / EA exceeds its type's limit is not a solution but a failure of the cable (statics:
/// infeasible; workspace: status over_strained; dynamics: the run fails).
///
/// The limit is the strain at the breaking load, breaking_load / EA, when the type gives a
/// breaking load; otherwise kDefaultStrainLimit. All cable models of cdpm are linearly elastic
/// (T = EA eps), which no rope is near 10 %: steel wire ropes break at about 1-2 %, synthetic
/// fibre ropes at about 3-10 %.

#include "cdpm/model/case.hpp"

namespace cdpm {

/// Strain limit of a cable type without a breaking load (dimensionless).
inline constexpr double kDefaultStrainLimit = 0.1;

/// Admissible strain of cable type `t`: breaking_load / EA when given, else kDefaultStrainLimit.
double StrainLimit(const CableType& t);

/// Strain of a cable of axial stiffness EA (N) at tension T (N): T / EA (Hooke's law of the
/// static cable models; the discretised cables compute theirs from the node positions).
inline double StrainAt(double T, double EA) { return T / EA; }

/// Whether strain `eps` exceeds the limit of `t` (a NaN strain exceeds every limit).
inline bool StrainExceeds(double eps, const CableType& t) { return !(eps <= StrainLimit(t)); }

}  // namespace cdpm

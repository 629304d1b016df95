#include "cdpm/cables/strain_limit.hpp"

namespace cdpm {

double StrainLimit(const CableType& t) {
  if (t.breaking_load && *t.breaking_load > 0.0 && t.EA > 0.0) return *t.breaking_load / t.EA;
  return kDefaultStrainLimit;
}

}  // namespace cdpm

#pragma once
// The typed suite's kinds: taken from the library's list of methods, so every test that runs
// over AllKinds() (or the adaptive / implicit ones) also tests a method added to the list.
#include <vector>

#include "cdpm/dynamics/integrator.hpp"

namespace cdpm::testing {

inline std::vector<IntegratorKind> KindsWhere(bool (*keep)(const IntegratorInfo&)) {
  std::vector<IntegratorKind> v;
  for (const IntegratorInfo& k : Integrators()) {
    if (keep(k)) v.push_back(k.kind);
  }
  return v;
}
inline std::vector<IntegratorKind> AllKinds() {
  return KindsWhere([](const IntegratorInfo&) { return true; });
}
inline std::vector<IntegratorKind> AdaptiveKinds() {
  return KindsWhere([](const IntegratorInfo& k) { return k.adaptive; });
}
inline std::vector<IntegratorKind> ImplicitKinds() {
  return KindsWhere([](const IntegratorInfo& k) { return k.implicit; });
}
inline bool Adaptive(IntegratorKind k) { return InfoOf(k).adaptive; }
inline bool Implicit(IntegratorKind k) { return InfoOf(k).implicit; }

}  // namespace cdpm::testing

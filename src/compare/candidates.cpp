// The candidate lists of the comparisons, built from the effect and correction registries
// (cdpm/model/effect_registry.hpp): every candidate's apply is the registry's SetEffectValue or
// correction, the same change WriteCaseWithChanges makes.

#include <memory>

#include "cdpm/compare/diagnosis.hpp"
#include "cdpm/model/effect_registry.hpp"

namespace cdpm {

std::vector<Candidate> RegistryCandidates(const Case& c, const FitContext& ctx) {
  std::vector<Candidate> v;
  const unsigned comparison = ctx.dynamic ? kDynamics : kStatics;
  for (const EffectSpec& spec : EffectRegistry()) {
    if ((spec.compared & comparison) == 0 || !spec.fit) continue;
    for (const EffectFit& f : spec.fit(c, ctx)) {
      const EffectSpec* s = &spec;  // the registry outlives every candidate
      Candidate cd = MakeCandidate(
          spec.key, f.parameter, f.lo, f.hi, false, f.base,
          [s, parameter = f.parameter](Case& k, double x) { SetEffectValue(k, *s, parameter, x); });
      cd.discrete = f.discrete;
      cd.output_only = f.output_only;
      cd.global = spec.structural;
      cd.surrogate = spec.quasi_static && !f.output_only;
      v.push_back(std::move(cd));
    }
  }
  // Corrections are relative to the case as given, shared by all of them.
  const auto base = std::make_shared<const Case>(c);
  for (const CorrectionSpec& spec : CorrectionRegistry()) {
    for (const EffectFit& f : spec.fit(c, ctx)) {
      const CorrectionSpec* s = &spec;
      Candidate cd = MakeCandidate(
          spec.name, f.parameter, f.lo, f.hi, true, f.base,
          [s, base, parameter = f.parameter](Case& k, double x) { s->apply(k, *base, parameter, x); });
      cd.discrete = f.discrete;
      cd.output_only = f.output_only;
      cd.global = spec.structural;
      cd.surrogate = spec.quasi_static && !f.output_only;
      v.push_back(std::move(cd));
    }
  }
  return v;
}

std::vector<Candidate> ParameterCandidates(const Case& c, double span) {
  FitContext ctx;  // a static context: the corrections both comparisons share
  ctx.span = span;
  std::vector<Candidate> v;
  for (Candidate& cd : RegistryCandidates(c, ctx)) {
    if (cd.is_parameter) v.push_back(std::move(cd));
  }
  return v;
}

}  // namespace cdpm

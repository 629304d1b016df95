// ARKODE ARKStep, implicit only: adaptive diagonally implicit Runge-Kutta with Newton
// iterations and the same sparse KLU Jacobian as CVODE.
#include <memory>

#include "arkstep_stepper.hpp"

namespace cdpm::internal {

namespace {

class ArkodeDirkStepper final : public ArkStepStepper {
 public:
  // No explicit part: ARKStep's default order-4 DIRK table (SDIRK 5-3-4, L-stable).
  explicit ArkodeDirkStepper(const Problem& p) : ArkStepStepper(p, "ARKODE ARKStep", nullptr, RhsCallback) {
    // ARKODE's advice for stiff problems: the Lagrange interpolant does not use f, which can
    // be large and noisy there, for the dense output.
    Check(ARKStepSetInterpolantType(mem_, ARK_INTERP_LAGRANGE), "ARKStepSetInterpolantType");
    ConfigureCommon(p.opt, true);
  }
};

}  // namespace

std::unique_ptr<Stepper> MakeArkodeDirkStepper(const Problem& p) {
  return std::make_unique<ArkodeDirkStepper>(p);
}

}  // namespace cdpm::internal

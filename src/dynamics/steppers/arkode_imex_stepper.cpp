// ARKODE ARKStep IMEX: the additive Runge-Kutta pair ARK4(3)6L of Kennedy & Carpenter (2003),
// order 4 with an embedded order-3 error estimate. The stiff part f_I (the cables' elastic
// forces and x' = v) goes through the L-stable, stiffly accurate ESDIRK table, with Newton
// iterations on the same sparse KLU Jacobian as the other implicit methods (never dense); the
// rest f_E (gravity, drag, transport, gyroscopic terms) through the explicit table, one
// evaluation per stage. Modes far above 1 / h (the cables' axial modes) are damped by the
// implicit table (R(infinity) = 0) instead of limiting the step.
#include <memory>

#include "arkstep_stepper.hpp"

namespace cdpm::internal {

namespace {

class ArkodeImexStepper final : public ArkStepStepper {
 public:
  explicit ArkodeImexStepper(const Problem& p)
      : ArkStepStepper(p, "ARKODE ARKStep IMEX", p.opt.explicit_part ? ExplicitCallback : nullptr,
                       p.opt.implicit_part ? ImplicitCallback : RhsCallback),
        fe_(p.opt.explicit_part),
        fi_(p.opt.implicit_part ? p.opt.implicit_part : p.f) {
    // The Newton matrix differentiates the implicit part only.
    DifferentiateForJacobian(fi_);
    if (p.opt.explicit_part) {
      Check(ARKStepSetTableNum(mem_, ARKODE_ARK436L2SA_DIRK_6_3_4, ARKODE_ARK436L2SA_ERK_6_3_4),
            "ARKStepSetTableNum");
    } else {
      Check(ARKStepSetTableNum(mem_, ARKODE_ARK436L2SA_DIRK_6_3_4, ARKODE_ERK_NONE), "ARKStepSetTableNum");
    }
    // As for the DIRK method: the Lagrange interpolant does not use the stiff f for the dense output.
    Check(ARKStepSetInterpolantType(mem_, ARK_INTERP_LAGRANGE), "ARKStepSetInterpolantType");
    ConfigureCommon(p.opt, true);
  }

 private:
  static ArkodeImexStepper* Self(void* user_data) {
    return static_cast<ArkodeImexStepper*>(static_cast<ArkStepStepper*>(user_data));
  }
  static int ExplicitCallback(double t, N_Vector y, N_Vector ydot, void* user_data) {
    ArkodeImexStepper* self = Self(user_data);
    return self->EvalRhs(self->fe_, t, y, ydot);
  }
  static int ImplicitCallback(double t, N_Vector y, N_Vector ydot, void* user_data) {
    ArkodeImexStepper* self = Self(user_data);
    return self->EvalRhs(self->fi_, t, y, ydot);
  }

  const RhsFunction& fe_;
  const RhsFunction& fi_;
};

}  // namespace

std::unique_ptr<Stepper> MakeArkodeImexStepper(const Problem& p) {
  return std::make_unique<ArkodeImexStepper>(p);
}

}  // namespace cdpm::internal

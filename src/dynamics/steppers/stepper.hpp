#pragma once
// The interface every integration method implements, private to src/ (no SUNDIALS here).
// Integrate() checks the arguments once, makes the method's stepper through the factory in the
// list of methods (integrator.cpp) and runs it. A new method is one class deriving from
// Stepper (or from SundialsStepper / ArkStepStepper for a SUNDIALS method), its factory
// declared below, and one row in that list (plus its IntegratorKind enumerator).
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cdpm/dynamics/integrator.hpp"

namespace cdpm::internal {

/// The arguments of one Integrate() call, already checked: y0 finite and non-empty, the output
/// times increasing from t0 with the last one after t0, the options valid for the method's
/// IntegratorInfo (a pattern of the right size when it needs one, max_step > 0 when it is not
/// adaptive). The references outlive the stepper.
struct Problem {
  const RhsFunction& f;
  double t0;
  const Eigen::VectorXd& y0;
  double t_end;  ///< the last output time
  const IntegratorOptions& opt;
  const Eigen::SparseMatrix<double>* pattern;  ///< non-null when the method needs_pattern
};

class Stepper {
 public:
  virtual ~Stepper() = default;
  /// Integrates over `times` (the checked output times), calling `out` at each; every failure
  /// is a value (reason, time, message, statistics), nothing after t_reached is output.
  /// Exceptions from `out` propagate.
  virtual IntegrationOutcome Run(const std::vector<double>& times, const OutputFunction& out) = 0;
  /// An exception a callback threw where it could not propagate (inside a C library), to be
  /// rethrown by Integrate() once the stepper is destroyed.
  virtual std::exception_ptr TakeError() { return nullptr; }
};

using StepperFactory = std::unique_ptr<Stepper> (*)(const Problem&);

/// Thrown by a stepper's constructor when it cannot be set up (a SUNDIALS call failed);
/// Integrate() reports it as IntegrationReason::kSetupFailure.
class SetupError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The methods' factories, each defined beside its class.
std::unique_ptr<Stepper> MakeArkodeErkStepper(const Problem& p);
std::unique_ptr<Stepper> MakeCvodeBdfStepper(const Problem& p);
std::unique_ptr<Stepper> MakeArkodeDirkStepper(const Problem& p);
std::unique_ptr<Stepper> MakeArkodeImexStepper(const Problem& p);
std::unique_ptr<Stepper> MakeRk4Stepper(const Problem& p);

// Shared by the steppers' messages.
std::string TimeStr(double t);  ///< "%.12g"
std::string StepStr(double h);  ///< "%.3g"
IntegrationOutcome Failed(IntegrationReason reason, double t, std::string message,
                          IntegratorStats stats = {});

}  // namespace cdpm::internal

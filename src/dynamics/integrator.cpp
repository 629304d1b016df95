#include "cdpm/dynamics/integrator.hpp"

#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <utility>

#include "cdpm/core/error.hpp"
#include "steppers/stepper.hpp"

namespace cdpm {

namespace {

// ---------------------------------------------------------------- the list of methods

struct Method {
  IntegratorInfo info;
  internal::StepperFactory make;
};

// One row per method, in the order usage texts list them. Validation, the case reader, the
// usage texts and the typed tests read IntegratorInfo; Integrate() makes the stepper.
constexpr bool kExplicit = false, kImplicit = true, kNoPattern = false, kPattern = true, kFixed = false,
               kAdaptive = true;
const Method kMethods[] = {
    {{IntegratorKind::kArkodeErk, "arkode_erk",
      "ARKODE ERKStep: adaptive explicit Runge-Kutta, Dormand-Prince 5(4)", kExplicit, kNoPattern, kAdaptive},
     internal::MakeArkodeErkStepper},
    {{IntegratorKind::kCvodeBdf, "cvode_bdf",
      "CVODE: adaptive BDF (orders 1-5), Newton with a sparse KLU Jacobian", kImplicit, kPattern, kAdaptive},
     internal::MakeCvodeBdfStepper},
    {{IntegratorKind::kArkodeDirk, "arkode_dirk",
      "ARKODE ARKStep: adaptive diagonally implicit Runge-Kutta (SDIRK 5-3-4), sparse KLU Jacobian",
      kImplicit, kPattern, kAdaptive},
     internal::MakeArkodeDirkStepper},
    {{IntegratorKind::kArkodeImex, "arkode_imex",
      "ARKODE ARKStep IMEX: additive Runge-Kutta ARK4(3)6L, elastic cable forces implicit (sparse KLU), "
      "the rest explicit",
      kImplicit, kPattern, kAdaptive},
     internal::MakeArkodeImexStepper},
    {{IntegratorKind::kRk4, "rk4", "classical 4th-order Runge-Kutta with a fixed step (Du et al.)", kExplicit,
      kNoPattern, kFixed},
     internal::MakeRk4Stepper},
};

const Method* FindMethod(IntegratorKind k) {
  for (const Method& m : kMethods) {
    if (m.info.kind == k) return &m;
  }
  return nullptr;
}

std::string Num(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

std::span<const IntegratorInfo> Integrators() {
  static const std::vector<IntegratorInfo> infos = [] {
    std::vector<IntegratorInfo> v;
    for (const Method& m : kMethods) v.push_back(m.info);
    return v;
  }();
  return infos;
}

const IntegratorInfo& InfoOf(IntegratorKind k) {
  const Method* m = FindMethod(k);
  CDPM_DEMAND(m != nullptr, "InfoOf: an IntegratorKind without a row in the list of methods");
  return m->info;
}

std::string IntegratorNames(const std::string& separator) {
  std::string s;
  for (const Method& m : kMethods) s += (s.empty() ? "" : separator) + m.info.name;
  return s;
}

const char* ToString(IntegratorKind k) {
  const Method* m = FindMethod(k);
  return m != nullptr ? m->info.name : "unknown";
}

std::optional<IntegratorKind> IntegratorKindFromString(const std::string& s) {
  for (const Method& m : kMethods) {
    if (s == m.info.name) return m.info.kind;
  }
  return std::nullopt;
}

const char* ToString(IntegrationReason r) {
  switch (r) {
    case IntegrationReason::kOk:
      return "ok";
    case IntegrationReason::kStoppedByOutput:
      return "stopped_by_output";
    case IntegrationReason::kInvalidInput:
      return "invalid_input";
    case IntegrationReason::kSetupFailure:
      return "setup_failure";
    case IntegrationReason::kTooManySteps:
      return "too_many_steps";
    case IntegrationReason::kTooMuchAccuracy:
      return "too_much_accuracy";
    case IntegrationReason::kErrorTestFailures:
      return "error_test_failures";
    case IntegrationReason::kConvergenceFailures:
      return "convergence_failures";
    case IntegrationReason::kStepTooSmall:
      return "step_too_small";
    case IntegrationReason::kLinearSolverFailure:
      return "linear_solver_failure";
    case IntegrationReason::kRhsFailure:
      return "rhs_failure";
    case IntegrationReason::kNonFinite:
      return "non_finite";
    case IntegrationReason::kSolverFailure:
      return "solver_failure";
    case IntegrationReason::kInitialStateFailure:
      return "initial_state_failure";
  }
  return "unknown";
}

namespace internal {

std::string TimeStr(double t) { return Num("%.12g", t); }
std::string StepStr(double h) { return Num("%.3g", h); }

IntegrationOutcome Failed(IntegrationReason reason, double t, std::string message, IntegratorStats stats) {
  IntegrationOutcome r;
  r.reason = reason;
  r.t_reached = t;
  r.message = std::move(message);
  r.stats = stats;
  return r;
}

}  // namespace internal

namespace {

using internal::TimeStr;

// The arguments are checked once, before any stepper exists; each check returns an empty
// string when valid, else what is wrong.
std::string CheckTimes(double t0, const Eigen::VectorXd& y0, const std::vector<double>& times) {
  if (y0.size() == 0) return "the initial state is empty";
  if (!std::isfinite(t0)) return "t0 is not finite";
  if (!y0.allFinite()) return "non-finite initial state at t = " + TimeStr(t0) + " s";
  for (std::size_t k = 0; k < times.size(); ++k) {
    if (!std::isfinite(times[k])) return "output_times[" + std::to_string(k) + "] is not finite";
    if (k == 0 ? times[k] < t0 : times[k] <= times[k - 1]) {
      return "output_times must increase from t0 = " + TimeStr(t0) + " (output_times[" + std::to_string(k) +
             "] = " + TimeStr(times[k]) + ")";
    }
  }
  return {};
}

std::string CheckSteps(const IntegratorInfo& info, const IntegratorOptions& opt) {
  if (!(opt.max_step >= 0.0) || !std::isfinite(opt.max_step)) {
    return "max_step must be >= 0 (got " + Num("%g", opt.max_step) + ")";
  }
  if (!(opt.max_steps > 0)) return "max_steps must be > 0 (got " + std::to_string(opt.max_steps) + ")";
  if (!info.adaptive && !(opt.max_step > 0.0)) {
    return std::string(info.name) +
           " takes fixed steps h = max_step: IntegratorOptions::max_step must be > 0 (got " +
           Num("%g", opt.max_step) + ")";
  }
  if (info.adaptive && (!(opt.initial_step >= 0.0) || !std::isfinite(opt.initial_step))) {
    return "initial_step must be >= 0 (got " + Num("%g", opt.initial_step) + ")";
  }
  return {};
}

// Adaptive methods only: a fixed step has no tolerances.
std::string CheckTolerances(Eigen::Index n, const IntegratorOptions& opt) {
  if (!(opt.rtol >= 0.0) || !std::isfinite(opt.rtol)) {
    return "rtol must be >= 0 (got " + Num("%g", opt.rtol) + ")";
  }
  if (opt.atol_vector.size() > 0) {
    if (opt.atol_vector.size() != n) {
      return "atol_vector has " + std::to_string(opt.atol_vector.size()) + " components, the state has " +
             std::to_string(n);
    }
    if (!opt.atol_vector.allFinite() || opt.atol_vector.minCoeff() < 0.0) {
      return "atol_vector must be finite and >= 0";
    }
    if (opt.rtol == 0.0 && opt.atol_vector.minCoeff() == 0.0) {
      return "rtol = 0 needs every atol_vector entry > 0";
    }
    return {};
  }
  if (!(opt.atol >= 0.0) || !std::isfinite(opt.atol)) {
    return "atol must be >= 0 (got " + Num("%g", opt.atol) + ")";
  }
  if (opt.rtol == 0.0 && opt.atol == 0.0) return "rtol and atol cannot both be 0";
  return {};
}

// Methods that need the Jacobian's sparsity pattern only.
std::string CheckPattern(const IntegratorInfo& info, Eigen::Index n, const IntegratorOptions& opt,
                         const Eigen::SparseMatrix<double>* pattern) {
  if (pattern == nullptr) {
    return std::string(info.name) + " needs the Jacobian's sparsity pattern (pattern == nullptr)";
  }
  if (pattern->rows() != n || pattern->cols() != n) {
    return "the sparsity pattern is " + std::to_string(pattern->rows()) + " x " +
           std::to_string(pattern->cols()) + ", the state has " + std::to_string(n) + " components";
  }
  if (opt.jacobian) {
    // The analytic Jacobian writes the pattern's own entries: they must be the CSC structure
    // the solver uses, which always has the diagonal.
    if (!pattern->isCompressed()) return "an analytic Jacobian needs a compressed sparsity pattern";
    for (Eigen::Index j = 0; j < n; ++j) {
      bool found = false;
      for (Eigen::SparseMatrix<double>::InnerIterator it(*pattern, j); it; ++it) found |= it.row() == j;
      if (!found) {
        return "an analytic Jacobian needs the diagonal in the sparsity pattern (missing at " +
               std::to_string(j) + ")";
      }
    }
  }
  return {};
}

std::string ValidateInputs(const IntegratorInfo& info, double t0, const Eigen::VectorXd& y0,
                           const std::vector<double>& times, const IntegratorOptions& opt,
                           const Eigen::SparseMatrix<double>* pattern) {
  if (std::string e = CheckTimes(t0, y0, times); !e.empty()) return e;
  if (std::string e = CheckSteps(info, opt); !e.empty()) return e;
  if (info.kind == IntegratorKind::kArkodeImex &&
      static_cast<bool>(opt.explicit_part) != static_cast<bool>(opt.implicit_part)) {
    // One part alone would be integrated beside all of f (the missing part's stand-in).
    return "explicit_part and implicit_part must be given together (or neither: all of f implicit)";
  }
  if (info.adaptive) {
    if (std::string e = CheckTolerances(y0.size(), opt); !e.empty()) return e;
  }
  if (info.needs_pattern) return CheckPattern(info, y0.size(), opt, pattern);
  return {};
}

}  // namespace

IntegrationOutcome Integrate(const RhsFunction& f, double t0, const Eigen::VectorXd& y0,
                             const std::vector<double>& output_times, const OutputFunction& out,
                             const IntegratorOptions& opt, const Eigen::SparseMatrix<double>* pattern) {
  const Method* method = FindMethod(opt.kind);
  if (method == nullptr) {
    return internal::Failed(IntegrationReason::kInvalidInput, t0,
                            "Integrate: unknown IntegratorKind " +
                                std::to_string(static_cast<int>(opt.kind)) + " (known: " + IntegratorNames() +
                                ")");
  }
  if (const std::string invalid = ValidateInputs(method->info, t0, y0, output_times, opt, pattern);
      !invalid.empty()) {
    return internal::Failed(IntegrationReason::kInvalidInput, t0,
                            std::string("Integrate (") + method->info.name + "): " + invalid);
  }
  IntegrationOutcome res;
  res.t_reached = t0;
  if (output_times.empty()) return res;
  if (output_times.back() == t0) {  // only the initial sample: no stepper needed
    if (!out(t0, y0)) res.reason = IntegrationReason::kStoppedByOutput;
    return res;
  }

  const internal::Problem problem{f, t0, y0, output_times.back(), opt, pattern};
  std::unique_ptr<internal::Stepper> stepper;
  try {
    stepper = method->make(problem);
  } catch (const internal::SetupError& e) {
    return internal::Failed(IntegrationReason::kSetupFailure, t0, e.what());
  }
  res = stepper->Run(output_times, out);  // an exception from `out` unwinds through the stepper
  const std::exception_ptr error = stepper->TakeError();
  stepper.reset();  // the solver is freed: now a callback's exception may continue
  if (error) std::rethrow_exception(error);
  return res;
}

}  // namespace cdpm

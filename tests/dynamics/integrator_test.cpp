// The time-integrator wrapper: every kind against closed-form solutions, RK4's order, stiff
// efficiency of the implicit methods, the coloured sparse finite-difference Jacobian, and the
// failure paths (non-finite or rejected states, exceptions, early stop, invalid options).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cdpm/dynamics/cable_system.hpp"
#include "cdpm/dynamics/integrator.hpp"
#include "cdpm/io/case_reader.hpp"
#include "cdpm/statics/inverse_statics.hpp"
#include "dynamics/equilibrium_support.hpp"
#include "typed_integrators.hpp"
// Test hook: the Jacobian builder is private to src/ (it is plain Eigen, no SUNDIALS).
#include "../../src/dynamics/sparse_fd_jacobian.hpp"

namespace {

using cdpm::IntegrationOutcome;
using cdpm::IntegratorKind;
using cdpm::IntegratorOptions;
using Reason = cdpm::IntegrationReason;
using Eigen::Ref;
using Eigen::VectorXd;

using cdpm::testing::Adaptive;
using cdpm::testing::AdaptiveKinds;
using cdpm::testing::AllKinds;
using cdpm::testing::Implicit;
using cdpm::testing::ImplicitKinds;

struct Run {
  IntegrationOutcome outcome;
  std::vector<double> t;
  std::vector<VectorXd> y;
  long rhs_calls = 0;
};

Run Integrate(const cdpm::RhsFunction& f, double t0, const VectorXd& y0, const std::vector<double>& times,
              const IntegratorOptions& opt, const Eigen::SparseMatrix<double>* pattern) {
  Run r;
  const cdpm::RhsFunction counted = [&](double t, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ++r.rhs_calls;
    return f(t, y, ydot);
  };
  r.outcome = cdpm::Integrate(
      counted, t0, y0, times,
      [&](double t, const VectorXd& y) {
        r.t.push_back(t);
        r.y.push_back(y);
        return true;
      },
      opt, pattern);
  return r;
}

std::vector<double> Grid(double t0, double t1, int n) {
  std::vector<double> g;
  for (int i = 1; i <= n; ++i) g.push_back(t0 + (t1 - t0) * i / n);
  return g;
}

Eigen::SparseMatrix<double> Dense(int n) {
  Eigen::MatrixXd ones = Eigen::MatrixXd::Ones(n, n);
  return ones.sparseView();
}

IntegratorOptions Options(IntegratorKind kind, double rtol, double atol, double rk4_step) {
  IntegratorOptions o;
  o.kind = kind;
  o.rtol = rtol;
  o.atol = atol;
  if (!Adaptive(kind)) o.max_step = rk4_step;  // the fixed step
  return o;
}

// y_i' = -lambda_i y_i
const VectorXd kLambda = (VectorXd(3) << 1.0, 0.5, 3.0).finished();
bool Decay(double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
  ydot = -kLambda.cwiseProduct(y);
  return true;
}

// x'' = -omega^2 x as y = (x, v)
constexpr double kOmega = 2.0;
bool Oscillator(double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
  ydot[0] = y[1];
  ydot[1] = -kOmega * kOmega * y[0];
  return true;
}

}  // namespace

TEST_CASE("the list of integrators: unique round-trip names, descriptions, consistent flags", "[dynamics]") {
  REQUIRE(cdpm::Integrators().size() >= 4);
  std::string joined;
  for (const cdpm::IntegratorInfo& k : cdpm::Integrators()) {
    INFO(k.name);
    REQUIRE(cdpm::IntegratorKindFromString(k.name) == k.kind);
    CHECK(std::string(cdpm::ToString(k.kind)) == k.name);
    CHECK(&cdpm::InfoOf(k.kind) != nullptr);
    CHECK(std::string(cdpm::InfoOf(k.kind).name) == k.name);
    CHECK(std::string(k.description).size() > 10);
    CHECK(k.implicit == k.needs_pattern);  // the implicit methods solve with the sparse Jacobian
    joined += (joined.empty() ? "" : ", ") + std::string(k.name);
  }
  CHECK(cdpm::IntegratorNames() == joined);
  // The names are the case files' contract (formats.md: simulation.integrator).
  CHECK(std::string(cdpm::ToString(IntegratorKind::kCvodeBdf)) == "cvode_bdf");
  CHECK(std::string(cdpm::ToString(IntegratorKind::kArkodeErk)) == "arkode_erk");
  CHECK(std::string(cdpm::ToString(IntegratorKind::kArkodeDirk)) == "arkode_dirk");
  CHECK(std::string(cdpm::ToString(IntegratorKind::kRk4)) == "rk4");
  CHECK_FALSE(cdpm::IntegratorKindFromString("auto").has_value());
  CHECK_FALSE(Adaptive(IntegratorKind::kRk4));
  CHECK(Implicit(IntegratorKind::kCvodeBdf));
  CHECK_FALSE(Implicit(IntegratorKind::kArkodeErk));
}

TEST_CASE("every integrator follows exponential decay and a harmonic oscillator", "[dynamics]") {
  // rtol = 1e-10: the global error of a well-conditioned problem stays within a few hundred
  // times the local tolerance over these spans (a decay contracts errors; the oscillator,
  // 3 periods, accumulates them linearly). RK4 with h = 1e-3: C h^4 with C ~ (omega^5 T)/120.
  const double rtol = 1e-10, atol = 1e-12;
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  const IntegratorOptions opt = Options(kind, rtol, atol, 1e-3);
  const double tol = Adaptive(kind) ? 1e-7 : 1e-10;
  {
    const VectorXd y0 = (VectorXd(3) << 1.0, -2.0, 0.5).finished();
    const Eigen::SparseMatrix<double> pattern = Eigen::MatrixXd::Identity(3, 3).sparseView();
    const std::vector<double> times = Grid(0.0, 3.0, 30);
    const Run r = Integrate(Decay, 0.0, y0, times, opt, &pattern);
    REQUIRE(r.outcome.ok());
    INFO(r.outcome.message);
    REQUIRE(r.t.size() == times.size());
    CHECK(r.outcome.t_reached == times.back());
    double err = 0.0;
    for (std::size_t k = 0; k < times.size(); ++k) {
      REQUIRE(r.t[k] == times[k]);  // output exactly at the requested times
      const VectorXd exact = y0.cwiseProduct((-kLambda * times[k]).array().exp().matrix());
      err = std::max(err, (r.y[k] - exact).cwiseAbs().maxCoeff());
    }
    INFO("decay max error " << err << ", steps " << r.outcome.stats.steps << ", rhs evals "
                            << r.outcome.stats.rhs_evals);
    CHECK(err < tol);
    CHECK(r.outcome.stats.steps > 0);
    // The reported count includes the finite-difference Jacobian's evaluations.
    CHECK(r.outcome.stats.rhs_evals == r.rhs_calls);
  }
  {
    const VectorXd y0 = (VectorXd(2) << 1.0, 0.0).finished();
    Eigen::SparseMatrix<double> pattern(2, 2);
    pattern.insert(0, 1) = 1.0;
    pattern.insert(1, 0) = 1.0;
    const double period = 2.0 * M_PI / kOmega;
    const std::vector<double> times = Grid(0.0, 3.0 * period, 60);
    const Run r = Integrate(Oscillator, 0.0, y0, times, opt, &pattern);
    REQUIRE(r.outcome.ok());
    REQUIRE(r.t.size() == times.size());
    double err = 0.0;
    for (std::size_t k = 0; k < times.size(); ++k) {
      err = std::max({err, std::abs(r.y[k][0] - std::cos(kOmega * times[k])),
                      std::abs(r.y[k][1] + kOmega * std::sin(kOmega * times[k])) / kOmega});
    }
    INFO("oscillator max error " << err << ", steps " << r.outcome.stats.steps << ", rhs evals "
                                 << r.outcome.stats.rhs_evals);
    CHECK(err < tol);
    CHECK(r.outcome.stats.rhs_evals == r.rhs_calls);
  }
}

TEST_CASE("RK4 converges with order 4 and lands exactly on output times", "[dynamics]") {
  // y' = -y on [0, 1]: halving h divides the error by 2^4 = 16 (the leading term dominates:
  // the next one is O(h) smaller, ~5% at h = 0.1).
  const VectorXd y0 = VectorXd::Ones(1);
  auto f = [](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot = -y;
    return true;
  };
  std::vector<double> errors;
  for (const double h : {0.1, 0.05, 0.025, 0.0125}) {
    IntegratorOptions opt = Options(IntegratorKind::kRk4, 0, 0, h);
    const Run r = Integrate(f, 0.0, y0, {1.0}, opt, nullptr);
    REQUIRE(r.outcome.ok());
    CHECK(r.outcome.stats.steps == std::lround(1.0 / h));  // multiples of h: no extra step
    CHECK(r.outcome.stats.rhs_evals == 4 * r.outcome.stats.steps);
    errors.push_back(std::abs(r.y.back()[0] - std::exp(-1.0)));
  }
  for (std::size_t i = 1; i < errors.size(); ++i) {
    const double ratio = errors[i - 1] / errors[i];
    INFO("h = " << 0.1 / std::pow(2.0, i - 1) << ": error " << errors[i - 1] << ", ratio " << ratio);
    CHECK(ratio == Approx(16.0).margin(1.0));
  }

  // Output times that are not multiples of h: the last step before each one is shortened.
  IntegratorOptions opt = Options(IntegratorKind::kRk4, 0, 0, 0.1);
  const std::vector<double> times = {0.0, 0.25, 0.7, 1.0};
  const Run r = Integrate(f, 0.0, y0, times, opt, nullptr);
  REQUIRE(r.outcome.ok());
  REQUIRE(r.t == times);
  CHECK(r.y[0][0] == 1.0);  // the t0 sample is the initial state
  CHECK(r.outcome.stats.steps == 3 + 5 + 3);
  for (std::size_t k = 0; k < times.size(); ++k) {
    CHECK(r.y[k][0] == Approx(std::exp(-times[k])).epsilon(1e-6));
  }
}

TEST_CASE("implicit methods need far fewer RHS evaluations than ERK on a stiff system", "[dynamics]") {
  // y' = A y with eigenvalues -1 and -1e5 (eigenvectors (1, 1) and (1, -1)). An explicit method
  // is held to h ~ 3.3 / 1e5 by stability over the whole span; BDF and DIRK are not.
  const double l1 = -1.0, l2 = -1e5;
  Eigen::Matrix2d A;
  A << l1 + l2, l1 - l2, l1 - l2, l1 + l2;
  A *= 0.5;
  auto f = [A](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot.noalias() = A * y;
    return true;
  };
  const VectorXd y0 = (VectorXd(2) << 2.0, 0.0).finished();  // = (1, 1) + (1, -1)
  auto exact = [&](double t) {
    return VectorXd(
        (VectorXd(2) << std::exp(l1 * t) + std::exp(l2 * t), std::exp(l1 * t) - std::exp(l2 * t)).finished());
  };
  const std::vector<double> times = Grid(0.0, 10.0, 100);
  const Eigen::SparseMatrix<double> pattern = Dense(2);
  long fewest_explicit = std::numeric_limits<long>::max(), most_implicit = 0;
  for (const IntegratorKind kind : AdaptiveKinds()) {
    const Run r = Integrate(f, 0.0, y0, times, Options(kind, 1e-6, 1e-9, 0.0), &pattern);
    INFO(cdpm::ToString(kind) << ": " << r.outcome.message);
    REQUIRE(r.outcome.ok());
    double err = 0.0;
    for (std::size_t k = 0; k < times.size(); ++k) {
      err = std::max(err, (r.y[k] - exact(times[k])).cwiseAbs().maxCoeff());
    }
    INFO("max error " << err << ", steps " << r.outcome.stats.steps << ", rhs evals "
                      << r.outcome.stats.rhs_evals << ", jacobians " << r.outcome.stats.jac_evals);
    CHECK(err < 1e-4);  // 100 x rtol relative to the O(1) solution
    CHECK(r.outcome.stats.rhs_evals == r.rhs_calls);
    if (Implicit(kind)) {
      CHECK(r.outcome.stats.jac_evals > 0);
      CHECK(r.outcome.stats.linear_setups > 0);
      most_implicit = std::max(most_implicit, r.outcome.stats.rhs_evals);
    } else {
      CHECK(r.outcome.stats.rhs_evals > 100'000);  // the stability limit: ~3e5 steps of 6-7 stages
      fewest_explicit = std::min(fewest_explicit, r.outcome.stats.rhs_evals);
    }
  }
  INFO("RHS evaluations: fewest of an explicit method " << fewest_explicit << ", most of an implicit one "
                                                        << most_implicit);
  CHECK(most_implicit > 0);
  CHECK(100 * most_implicit < fewest_explicit);
}

// ---------------------------------------------------------------- physics over every method

namespace {

// Tolerances of the typed suite: adaptive methods at rtol 1e-10 keep global errors of these
// well-conditioned problems within ~1e-7; RK4 with its step h has the error C h^4.
constexpr double kTightRtol = 1e-10, kTightAtol = 1e-12;

}  // namespace

TEST_CASE("every integrator follows a damped oscillator's closed-form decay", "[dynamics]") {
  // x'' + 2 zeta w x' + w^2 x = 0, x(0) = 1, x'(0) = 0, underdamped:
  //   x = e^{-zeta w t} (cos(wd t) + zeta w / wd sin(wd t)),  wd = w sqrt(1 - zeta^2).
  // The envelope decays by e^{-2 pi zeta w / wd} per period: a wrong damping shows at once.
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  const double w = 3.0, zeta = 0.05, wd = w * std::sqrt(1.0 - zeta * zeta);
  auto f = [&](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot[0] = y[1];
    ydot[1] = -w * w * y[0] - 2.0 * zeta * w * y[1];
    return true;
  };
  auto x_exact = [&](double t) {
    return std::exp(-zeta * w * t) * (std::cos(wd * t) + zeta * w / wd * std::sin(wd * t));
  };
  const double period = 2.0 * M_PI / wd;
  const std::vector<double> times = Grid(0.0, 10.0 * period, 200);
  const Eigen::SparseMatrix<double> pattern = Dense(2);
  const Run r = Integrate(f, 0.0, (VectorXd(2) << 1.0, 0.0).finished(), times,
                          Options(kind, kTightRtol, kTightAtol, 1e-3), &pattern);
  INFO(r.outcome.message);
  REQUIRE(r.outcome.ok());
  REQUIRE(r.t == times);
  double err = 0.0;
  for (std::size_t k = 0; k < times.size(); ++k) err = std::max(err, std::abs(r.y[k][0] - x_exact(times[k])));
  INFO("max error " << err << " (amplitude after 10 periods " << std::exp(-zeta * w * times.back()) << ")");
  // arkode_dirk had 1.7e-5 here at rtol 1e-10 with ARKODE's default Newton settings (a stale
  // Newton matrix accepted unconverged stages); ArkStepStepper's settings fix it.
  CHECK(err < (!Adaptive(kind) ? 1e-9 : 1e-7));
  // The decay itself: the amplitude after 10 periods, 4.3 % of the initial one.
  CHECK(r.y.back()[0] == Approx(x_exact(times.back())).margin(1e-7));
}

TEST_CASE("every integrator follows a stiff linear decay onto its slow solution", "[dynamics]") {
  // y' = -k (y - cos t) - sin t: y = cos t + (y0 - 1) e^{-k t}, k = 1e3. The fast transient
  // dies within 1e-2 s; the methods must then track cos t (adaptive explicit ones at their
  // stability limit; RK4 with h k = 0.01, which resolves the transient to ~1e-12).
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  const double kf = 1e3;
  auto f = [&](double t, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot[0] = -kf * (y[0] - std::cos(t)) - std::sin(t);
    return true;
  };
  const std::vector<double> times = {1e-4, 1e-3, 1e-2, 0.1, 0.5, 1.0, 2.0};
  const Eigen::SparseMatrix<double> pattern = Dense(1);
  const Run r =
      Integrate(f, 0.0, VectorXd::Constant(1, 3.0), times, Options(kind, 1e-8, 1e-10, 1e-5), &pattern);
  INFO(r.outcome.message);
  REQUIRE(r.outcome.ok());
  REQUIRE(r.t == times);
  for (std::size_t k = 0; k < times.size(); ++k) {
    const double exact = std::cos(times[k]) + 2.0 * std::exp(-kf * times[k]);
    INFO("t = " << times[k] << ": " << r.y[k][0] << " vs " << exact);
    CHECK(r.y[k][0] == Approx(exact).epsilon(1e-6).margin(1e-8));
  }
}

TEST_CASE("every integrator outputs exactly at irregular times, t0 included", "[dynamics]") {
  // Output times closer than a step, not multiples of RK4's step, and one at t0: each sample is
  // at its time exactly, in order, and equals the closed form there (interpolated or stepped to).
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  const std::vector<double> times = {0.0, 1e-9, 0.0101, 0.0102, 0.333, 0.5, 0.5 + 1e-7, 1.7, 3.0};
  const Eigen::SparseMatrix<double> pattern = Eigen::MatrixXd::Identity(3, 3).sparseView();
  const VectorXd y0 = (VectorXd(3) << 1.0, -2.0, 0.5).finished();
  const Run r = Integrate(Decay, 0.0, y0, times, Options(kind, kTightRtol, kTightAtol, 0.01), &pattern);
  INFO(r.outcome.message);
  REQUIRE(r.outcome.ok());
  REQUIRE(r.t == times);  // bit for bit
  CHECK(r.outcome.t_reached == times.back());
  CHECK(r.y[0] == y0);
  for (std::size_t k = 0; k < times.size(); ++k) {
    const VectorXd exact = y0.cwiseProduct((-kLambda * times[k]).array().exp().matrix());
    INFO("t = " << times[k]);
    CHECK((r.y[k] - exact).cwiseAbs().maxCoeff() < 1e-8);
  }
}

// ---------------------------------------------------------------- the coloured FD Jacobian

namespace {

// f_i = sum over the pattern's row i of c_ij * g(y_j) with a nonlinear g, so the FD Jacobian is
// only approximate and any wrong attribution of a difference to a column shows.
struct PatternRhs {
  Eigen::SparseMatrix<double> C;  // same structure as the pattern, random coefficients
  bool operator()(const Ref<const VectorXd>& y, Ref<VectorXd> fy) const {
    const VectorXd g = (y.array().sin() + 0.3 * y.array().square()).matrix();
    fy = C * g;
    return true;
  }
  Eigen::MatrixXd Exact(const VectorXd& y) const {
    const VectorXd dg = (y.array().cos() + 0.6 * y.array()).matrix();
    return Eigen::MatrixXd(C) * dg.asDiagonal();
  }
};

// Dense reference: one column at a time, with the same increments as the builder.
Eigen::MatrixXd DenseFd(const PatternRhs& f, const VectorXd& y) {
  const Eigen::Index n = y.size();
  const double sqrt_eps = std::sqrt(std::numeric_limits<double>::epsilon());
  VectorXd f0(n), f1(n), yp = y;
  f(y, f0);
  Eigen::MatrixXd J(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double yj = y[j] + sqrt_eps * std::max(std::abs(y[j]), 1.0);
    yp[j] = yj;
    f(yp, f1);
    J.col(j) = (f1 - f0) / (yj - y[j]);
    yp[j] = y[j];
  }
  return J;
}

PatternRhs RandomCoefficients(const Eigen::SparseMatrix<double>& pattern, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  PatternRhs f;
  f.C = pattern;
  for (int j = 0; j < f.C.outerSize(); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(f.C, j); it; ++it) it.valueRef() = u(rng);
  }
  return f;
}

void CheckColouringValid(const cdpm::internal::SparseFdJacobian& jac) {
  // No two columns of one colour may share a row.
  const Eigen::Index n = jac.n();
  std::vector<int> owner(static_cast<std::size_t>(n * jac.num_colours()), -1);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (std::int64_t p = jac.col_ptr()[j]; p < jac.col_ptr()[j + 1]; ++p) {
      int& o = owner[static_cast<std::size_t>(jac.row_idx()[p] * jac.num_colours() + jac.colour()[j])];
      INFO("row " << jac.row_idx()[p] << ", colour " << jac.colour()[j] << ": columns " << o << " and " << j);
      REQUIRE(o == -1);
      o = static_cast<int>(j);
    }
  }
}

void CheckAgainstDense(const Eigen::SparseMatrix<double>& pattern, std::mt19937& rng, int expected_colours) {
  const Eigen::Index n = pattern.rows();
  const PatternRhs f = RandomCoefficients(pattern, rng);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) y[i] = u(rng);
  y[0] = 0.0;  // exercises the typical-scale floor of the increment
  y[1] = 40.0;
  VectorXd f0(n);
  f(y, f0);

  cdpm::internal::SparseFdJacobian jac(pattern);
  CheckColouringValid(jac);
  if (expected_colours > 0) CHECK(jac.num_colours() == expected_colours);
  std::vector<double> values(static_cast<std::size_t>(jac.nnz()));
  int calls = 0;
  REQUIRE(jac.Fill(
      y, f0,
      [&](const Ref<const VectorXd>& yp, Ref<VectorXd> fp) {
        ++calls;
        return f(yp, fp);
      },
      values.data()));
  CHECK(calls == jac.num_colours());  // one RHS evaluation per colour

  const Eigen::MatrixXd J = Eigen::MatrixXd(jac.ToSparse(values.data()));
  const Eigen::MatrixXd ref = DenseFd(f, y);
  // The coloured differences perturb only columns a row does not depend on: the same numbers
  // as the one-column-at-a-time reference, up to rounding in the sums.
  const double scale = ref.cwiseAbs().maxCoeff();
  INFO("n = " << n << ", nnz = " << jac.nnz() << ", colours = " << jac.num_colours());
  CHECK((J - ref).cwiseAbs().maxCoeff() <= 1e-12 * scale);
  // And both approximate the analytic Jacobian to the forward-difference accuracy ~ sqrt(eps).
  CHECK((J - f.Exact(y)).cwiseAbs().maxCoeff() <= 1e-6 * scale);
  // Structural zeros outside the pattern stay zero in the reference, so nothing was dropped.
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      if (J(i, j) == 0.0 && ref(i, j) != 0.0) FAIL("entry (" << i << ", " << j << ") missing");
    }
  }
}

Eigen::SparseMatrix<double> Banded(int n, int half_width) {
  Eigen::SparseMatrix<double> p(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = std::max(0, j - half_width); i <= std::min(n - 1, j + half_width); ++i) p.insert(i, j) = 1.0;
  }
  p.makeCompressed();
  return p;
}

}  // namespace

TEST_CASE("the coloured sparse FD Jacobian equals a dense FD reference", "[dynamics]") {
  std::mt19937 rng(20240611);
  SECTION("tridiagonal: 3 colours") { CheckAgainstDense(Banded(12, 1), rng, 3); }
  SECTION("pentadiagonal: 5 colours") { CheckAgainstDense(Banded(30, 2), rng, 5); }
  SECTION("diagonal missing from the pattern is added") {
    Eigen::SparseMatrix<double> p(4, 4);
    p.insert(1, 0) = 1.0;
    p.insert(2, 3) = 1.0;
    cdpm::internal::SparseFdJacobian jac(p);
    CHECK(jac.nnz() == 6);
    CheckColouringValid(jac);
    CheckAgainstDense(p, rng, 0);
  }
  SECTION("arrow: cable chains coupled to a body") {
    // Three chains of 8 states each (tridiagonal blocks), each chain's end coupled to 6 body
    // states in the last rows and columns: the shape of the coupled cable-plus-body system.
    const int chain = 8, chains = 3, body = 6, n = chain * chains + body;
    Eigen::SparseMatrix<double> p(n, n);
    std::vector<Eigen::Triplet<double>> t;
    for (int c = 0; c < chains; ++c) {
      for (int i = 0; i < chain; ++i) {
        for (int j = std::max(0, i - 1); j <= std::min(chain - 1, i + 1); ++j) {
          t.emplace_back(c * chain + i, c * chain + j, 1.0);
        }
      }
      for (int b = 0; b < body; ++b) {
        t.emplace_back(c * chain + chain - 1, chain * chains + b, 1.0);
        t.emplace_back(chain * chains + b, c * chain + chain - 1, 1.0);
      }
    }
    for (int a = 0; a < body; ++a) {
      for (int b = 0; b < body; ++b) t.emplace_back(chain * chains + a, chain * chains + b, 1.0);
    }
    p.setFromTriplets(t.begin(), t.end());
    cdpm::internal::SparseFdJacobian jac(p);
    CHECK(jac.num_colours() < n / 2);  // far fewer evaluations than the n of a dense FD
    CheckAgainstDense(p, rng, 0);
  }
  SECTION("random sparse pattern") {
    const int n = 40;
    std::bernoulli_distribution b(0.08);
    Eigen::SparseMatrix<double> p(n, n);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        if (b(rng)) p.insert(i, j) = 1.0;
      }
    }
    CheckAgainstDense(p, rng, 0);
  }
}

TEST_CASE("CVODE with the sparse Jacobian solves a stiff banded chain", "[dynamics]") {
  // A diffusion chain y_i' = k (y_{i-1} - 2 y_i + y_{i+1}) - y_i^3 with k = 1e4: stiff
  // (eigenvalues down to -4e4) and tridiagonal; the implicit methods, through KLU and the
  // coloured Jacobian (3 RHS evaluations each), must agree with a tightly solved ERK reference.
  const int n = 20;
  const double kd = 1e4;
  auto f = [&](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    for (int i = 0; i < n; ++i) {
      const double left = i > 0 ? y[i - 1] : 0.0, right = i + 1 < n ? y[i + 1] : 0.0;
      ydot[i] = kd * (left - 2.0 * y[i] + right) - y[i] * y[i] * y[i];
    }
    return true;
  };
  VectorXd y0(n);  // the slowest mode plus the fastest, which decays within ~1e-4 s
  for (int i = 0; i < n; ++i) y0[i] = std::sin(M_PI * (i + 1) / (n + 1)) + 0.5 * (i % 2 == 0 ? 1.0 : -1.0);
  const Eigen::SparseMatrix<double> pattern = Banded(n, 1);
  const std::vector<double> times = {1e-3, 0.01, 0.5};
  const Run ref = Integrate(f, 0.0, y0, times, Options(IntegratorKind::kArkodeErk, 1e-10, 1e-13, 0), nullptr);
  REQUIRE(ref.outcome.ok());
  for (const IntegratorKind kind : ImplicitKinds()) {
    const Run r = Integrate(f, 0.0, y0, times, Options(kind, 1e-8, 1e-12, 0), &pattern);
    INFO(cdpm::ToString(kind) << ": " << r.outcome.message << " steps " << r.outcome.stats.steps << " rhs "
                              << r.outcome.stats.rhs_evals << " jac " << r.outcome.stats.jac_evals);
    REQUIRE(r.outcome.ok());
    for (std::size_t k = 0; k < times.size(); ++k) {
      CHECK((r.y[k] - ref.y[k]).cwiseAbs().maxCoeff() < 1e-6 * ref.y[k].cwiseAbs().maxCoeff() + 1e-10);
    }
    CHECK(r.outcome.stats.rhs_evals < ref.outcome.stats.rhs_evals);
  }
}

// ---------------------------------------------------------------- failures and control flow

TEST_CASE("a derivative that turns NaN after t = 1 ends the run there", "[dynamics]") {
  auto f = [](double t, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot = -y;
    if (t > 1.0) ydot[1] = std::numeric_limits<double>::quiet_NaN();
    return true;
  };
  const VectorXd y0 = VectorXd::Ones(2);
  const Eigen::SparseMatrix<double> pattern = Dense(2);
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  const Run r = Integrate(f, 0.0, y0, Grid(0.0, 2.0, 40), Options(kind, 1e-6, 1e-9, 0.01), &pattern);
  INFO(r.outcome.message);
  CHECK(r.outcome.reason == Reason::kNonFinite);
  CHECK_FALSE(r.outcome.ok());
  CHECK(r.outcome.t_reached <= 1.0 + 1e-9);
  CHECK(r.outcome.t_reached >= 0.95);  // the steps closed in on t = 1
  CHECK_THAT(r.outcome.message, Catch::Contains("non-finite derivative at t = "));
  REQUIRE(!r.t.empty());
  CHECK(r.t.back() <= r.outcome.t_reached);  // nothing after t_reached is output
  CHECK(r.t.back() >= 0.95);
  for (const VectorXd& y : r.y) CHECK(y.allFinite());
}

TEST_CASE("a right-hand side that keeps rejecting the state fails with the cause", "[dynamics]") {
  auto f = [](double t, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot = -y;
    return t <= 0.5;
  };
  const VectorXd y0 = VectorXd::Ones(1);
  const Eigen::SparseMatrix<double> pattern = Dense(1);
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  const Run r = Integrate(f, 0.0, y0, {0.25, 1.0}, Options(kind, 1e-6, 1e-9, 0.01), &pattern);
  INFO(r.outcome.message);
  CHECK_FALSE(r.outcome.ok());
  CHECK(r.outcome.reason == Reason::kRhsFailure);
  CHECK(r.outcome.t_reached <= 0.5 + 1e-9);
  CHECK(r.outcome.t_reached >= 0.25);
  CHECK_THAT(r.outcome.message, Catch::Contains("rejected the state") && Catch::Contains("t = "));
  CHECK(r.t == std::vector<double>{0.25});
}

TEST_CASE("exceptions from the RHS and the output callback propagate out of Integrate", "[dynamics]") {
  const VectorXd y0 = VectorXd::Ones(2);
  const Eigen::SparseMatrix<double> pattern = Dense(2);
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  const IntegratorOptions opt = Options(kind, 1e-6, 1e-9, 0.01);
  auto throwing_rhs = [](double t, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) -> bool {
    if (t > 0.5) throw std::runtime_error("cable model exploded");
    ydot = -y;
    return true;
  };
  int outputs = 0;
  auto count = [&](double, const VectorXd&) {
    ++outputs;
    return true;
  };
  CHECK_THROWS_WITH(cdpm::Integrate(throwing_rhs, 0.0, y0, Grid(0, 1, 10), count, opt, &pattern),
                    "cable model exploded");
  CHECK(outputs <= 5);  // none after the last good time

  auto throwing_out = [](double t, const VectorXd&) -> bool {
    if (t > 0.3) throw std::logic_error("writer failed");
    return true;
  };
  const Eigen::SparseMatrix<double> pattern3 = Eigen::MatrixXd::Identity(3, 3).sparseView();
  CHECK_THROWS_AS(
      cdpm::Integrate(Decay, 0.0, VectorXd::Ones(3), Grid(0, 1, 10), throwing_out, opt, &pattern3),
      std::logic_error);
}

TEST_CASE("an output callback returning false stops the run early, successfully", "[dynamics]") {
  const Eigen::SparseMatrix<double> pattern = Eigen::MatrixXd::Identity(3, 3).sparseView();
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  std::vector<double> seen;
  const IntegrationOutcome o = cdpm::Integrate(
      Decay, 0.0, VectorXd::Ones(3), Grid(0.0, 1.0, 10),
      [&](double t, const VectorXd&) {
        seen.push_back(t);
        return seen.size() < 3;
      },
      Options(kind, 1e-6, 1e-9, 0.01), &pattern);
  CHECK(o.ok());
  CHECK(o.reason == Reason::kStoppedByOutput);
  CHECK(o.message.empty());
  CHECK(o.t_reached == Approx(0.3).margin(1e-15));
  CHECK(seen.size() == 3);
}

TEST_CASE("integrator options are honoured and invalid ones fail clearly", "[dynamics]") {
  const VectorXd y0 = VectorXd::Ones(3);
  const Eigen::SparseMatrix<double> pattern = Eigen::MatrixXd::Identity(3, 3).sparseView();
  const std::vector<double> times = Grid(0.0, 1.0, 4);

  SECTION("RK4 without a step") {
    IntegratorOptions opt;
    opt.kind = IntegratorKind::kRk4;
    const Run r = Integrate(Decay, 0.0, y0, times, opt, nullptr);
    CHECK(r.outcome.reason == Reason::kInvalidInput);
    CHECK(r.outcome.t_reached == 0.0);
    CHECK_THAT(r.outcome.message, Catch::Contains("max_step must be > 0"));
    CHECK(r.rhs_calls == 0);
    CHECK(r.t.empty());
  }
  SECTION("implicit methods without a pattern") {
    for (const cdpm::IntegratorInfo& k : cdpm::Integrators()) {
      if (!k.needs_pattern) continue;
      const Run r = Integrate(Decay, 0.0, y0, times, Options(k.kind, 1e-6, 1e-9, 0), nullptr);
      CHECK(r.outcome.reason == Reason::kInvalidInput);
      CHECK_THAT(r.outcome.message, Catch::Contains("sparsity pattern"));
    }
  }
  SECTION("decreasing output times, bad atol_vector") {
    const Run r =
        Integrate(Decay, 0.0, y0, {0.5, 0.2}, Options(IntegratorKind::kArkodeErk, 1e-6, 1e-9, 0), nullptr);
    CHECK_FALSE(r.outcome.ok());
    CHECK_THAT(r.outcome.message, Catch::Contains("output_times must increase"));
    IntegratorOptions opt = Options(IntegratorKind::kCvodeBdf, 1e-6, 1e-9, 0);
    opt.atol_vector = VectorXd::Constant(2, 1e-9);
    CHECK_THAT(Integrate(Decay, 0.0, y0, times, opt, &pattern).outcome.message,
               Catch::Contains("atol_vector"));
  }
  SECTION("max_step bounds the adaptive steps") {
    for (const IntegratorKind kind : AdaptiveKinds()) {
      IntegratorOptions opt = Options(kind, 1e-6, 1e-9, 0);
      opt.max_step = 0.01;
      const Run r = Integrate(Decay, 0.0, y0, times, opt, &pattern);
      REQUIRE(r.outcome.ok());
      CHECK(r.outcome.stats.steps >= 100);
      CHECK(r.outcome.stats.last_step <= 0.01 * (1 + 1e-12));
    }
  }
  SECTION("max_steps limits the whole run") {
    for (const IntegratorKind kind : AllKinds()) {
      IntegratorOptions opt = Options(kind, 1e-10, 1e-12, 0.001);
      opt.max_steps = 20;
      const Run r = Integrate(Decay, 0.0, y0, times, opt, &pattern);
      INFO(cdpm::ToString(kind) << ": " << r.outcome.message);
      CHECK(r.outcome.reason == Reason::kTooManySteps);
      CHECK_THAT(r.outcome.message, Catch::Contains("max_steps = 20") && Catch::Contains("t = "));
      CHECK(r.outcome.t_reached > 0.0);
      CHECK(r.outcome.t_reached < 1.0);
      CHECK(r.outcome.stats.steps <= 20);
    }
  }
  SECTION("a per-component atol_vector and an initial step are accepted") {
    for (const IntegratorKind kind : AdaptiveKinds()) {
      IntegratorOptions opt = Options(kind, 1e-8, 0.0, 0);
      opt.atol_vector = (VectorXd(3) << 1e-12, 1e-10, 1e-11).finished();
      opt.initial_step = 1e-6;
      const Run r = Integrate(Decay, 0.0, y0, times, opt, &pattern);
      REQUIRE(r.outcome.ok());
      CHECK(r.y.back()[0] == Approx(std::exp(-1.0)).epsilon(1e-6));
    }
  }
  SECTION("an output at t0 reports the initial state; no output times is a no-op") {
    for (const IntegratorKind kind : AllKinds()) {
      const Run r = Integrate(Decay, 0.0, y0, {0.0, 0.5}, Options(kind, 1e-6, 1e-9, 0.01), &pattern);
      REQUIRE(r.outcome.reason == Reason::kOk);
      REQUIRE(r.t == std::vector<double>{0.0, 0.5});
      CHECK(r.y[0] == y0);
      const Run none = Integrate(Decay, 0.0, y0, {}, Options(kind, 1e-6, 1e-9, 0.01), &pattern);
      CHECK(none.outcome.ok());
      CHECK(none.rhs_calls == 0);
    }
  }
}

TEST_CASE("a failing SUNDIALS set-up call is a kSetupFailure naming the call", "[dynamics]") {
  // Options only SUNDIALS checks: CVODE's BDF order is at most 5, KLU has orderings 0-2.
  const VectorXd y0 = VectorXd::Ones(3);
  const Eigen::SparseMatrix<double> pattern = Eigen::MatrixXd::Identity(3, 3).sparseView();
  IntegratorOptions opt = Options(IntegratorKind::kCvodeBdf, 1e-6, 1e-9, 0);
  opt.max_order = 7;
  const Run r = Integrate(Decay, 0.0, y0, Grid(0.0, 1.0, 4), opt, &pattern);
  CHECK(r.outcome.reason == Reason::kSetupFailure);
  CHECK_THAT(r.outcome.message, Catch::Contains("CVodeSetMaxOrd returned"));
  CHECK(r.t.empty());
  CHECK(r.rhs_calls == 0);
  for (const IntegratorKind kind : ImplicitKinds()) {
    IntegratorOptions o = Options(kind, 1e-6, 1e-9, 0);
    o.klu_ordering = 9;
    const Run k = Integrate(Decay, 0.0, y0, Grid(0.0, 1.0, 4), o, &pattern);
    INFO(cdpm::ToString(kind) << ": " << k.outcome.message);
    CHECK(k.outcome.reason == Reason::kSetupFailure);
    CHECK_THAT(k.outcome.message, Catch::Contains("SUNLinSol_KLUSetOrdering returned"));
    CHECK(k.t.empty());
  }
}

TEST_CASE("a solution that blows up in finite time ends at the singularity with a reason", "[dynamics]") {
  // y' = y^2, y(0) = 1: y = 1 / (1 - t), infinite at t = 1. The adaptive methods cut the step
  // until it collapses to the minimum (kStepTooSmall) just past the numerical solution's own
  // singularity (1 + O(rtol)); RK4's fixed steps jump over it into an overflow (kNonFinite).
  const IntegratorKind kind = GENERATE(from_range(AllKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  auto f = [](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot = y.cwiseProduct(y);
    return true;
  };
  const Eigen::SparseMatrix<double> pattern = Dense(1);
  const Run r =
      Integrate(f, 0.0, VectorXd::Ones(1), Grid(0.0, 2.0, 200), Options(kind, 1e-8, 1e-10, 1e-3), &pattern);
  INFO(r.outcome.message << " [" << cdpm::ToString(r.outcome.reason) << "]");
  CHECK_FALSE(r.outcome.ok());
  CHECK(r.outcome.reason == (Adaptive(kind) ? Reason::kStepTooSmall : Reason::kNonFinite));
  CHECK(r.outcome.t_reached > 0.99);
  // arkode_imex (here its implicit table alone: no split given) controls the error with the
  // order-3 embedding of ARK4(3)6L, which underestimates the local error on this growing
  // solution: measured 6e-5 relative at t = 0.27 and a collapse at 1 + 1.7e-6. The same in a
  // plain ARKODE 6.4 program with that table (28 steps, 1.5e-5 relative to t = 0.9, with the
  // maximum-order predictor or 6 Newton iterations; 81 steps, 3e-7 with ARKODE's defaults,
  // whose Newton convergence failures happen to keep the steps short).
  const bool imex = kind == IntegratorKind::kArkodeImex;
  CHECK(r.outcome.t_reached < (Adaptive(kind) ? 1.0 + (imex ? 1e-5 : 1e-6) : 1.0 + 3e-3));  // RK4: 3 steps
  REQUIRE(!r.t.empty());
  CHECK(r.t.back() <= r.outcome.t_reached);  // nothing output after the failure
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    if (r.t[k] <= 0.9) CHECK(r.y[k][0] == Approx(1.0 / (1.0 - r.t[k])).epsilon(imex ? 2e-4 : 1e-5));
  }
}

TEST_CASE("a wrong analytic Jacobian ends an implicit run with kConvergenceFailures", "[dynamics]") {
  // y' = -1e8 y with a Jacobian of 0: Newton becomes the fixed-point iteration y = y_p + gamma f(y),
  // which diverges unless gamma = h beta < 1e-8. From an initial step of 0.1, the step cuts on
  // convergence failures (x 0.25, at most 10 on one step) end above 0.1 x 0.25^10 ~ 1e-7:
  // the step fails on convergence with the step far above its minimum.
  const IntegratorKind kind = GENERATE(from_range(ImplicitKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  auto f = [](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot = -1e8 * y;
    return true;
  };
  IntegratorOptions opt = Options(kind, 1e-6, 1e-9, 0.0);
  opt.initial_step = 0.1;
  opt.jacobian = [](double, const Ref<const VectorXd>&, double* values) {
    values[0] = 0.0;
    return true;
  };
  const Eigen::SparseMatrix<double> pattern = Dense(1);
  const Run r = Integrate(f, 0.0, VectorXd::Ones(1), Grid(0.0, 1.0, 10), opt, &pattern);
  INFO(r.outcome.message << " [" << cdpm::ToString(r.outcome.reason) << "]");
  CHECK(r.outcome.reason == Reason::kConvergenceFailures);
  CHECK(r.outcome.stats.nonlinear_conv_fails >= 10);
  CHECK(r.t.empty());
}

TEST_CASE("a forcing no step can resolve ends an adaptive run with kErrorTestFailures", "[dynamics]") {
  // y' = 1e3 sin(1e9 t): from an initial step of 0.1 the error test fails 7 times on the first
  // step (the solvers' limit), each failure cutting h by at most ~10x, far from the ~1e-10 s
  // the forcing needs and far above the minimum step.
  const IntegratorKind kind = GENERATE(from_range(AdaptiveKinds()));
  INFO("integrator " << cdpm::ToString(kind));
  auto f = [](double t, const Ref<const VectorXd>&, Ref<VectorXd> ydot) {
    ydot[0] = 1e3 * std::sin(1e9 * t);
    return true;
  };
  IntegratorOptions opt = Options(kind, 1e-8, 1e-12, 0.0);
  opt.initial_step = 0.1;
  const Eigen::SparseMatrix<double> pattern = Dense(1);
  const Run r = Integrate(f, 0.0, VectorXd::Zero(1), Grid(0.0, 1.0, 10), opt, &pattern);
  INFO(r.outcome.message << " [" << cdpm::ToString(r.outcome.reason) << "]");
  CHECK(r.outcome.reason == Reason::kErrorTestFailures);
  CHECK(r.outcome.stats.error_test_fails >= 7);
  CHECK(r.t.empty());
}

// ---------------------------------------------------------------- no allocation in the hot loop

// Counts every malloc in the process (Eigen, std::function, SUNDIALS and KLU all allocate
// through it) by interposing glibc's malloc in this test program. Not under AddressSanitizer,
// which interposes malloc itself.
#if defined(__GLIBC__) && !defined(CDPM_SANITIZED) && !defined(__SANITIZE_ADDRESS__)
#include <atomic>
namespace {
std::atomic<long> g_mallocs{0};
}
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* malloc(std::size_t size) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}

TEST_CASE("no heap allocation between right-hand side calls once a run is set up", "[dynamics]") {
  // Covers the RHS wrapper, the driver loop and dense output, the coloured FD Jacobian and the
  // KLU refactorisations: nothing may allocate from the 10th RHS call to the last one.
  const int n = 30;
  const Eigen::SparseMatrix<double> pattern = Banded(n, 1);
  const VectorXd y0 = VectorXd::LinSpaced(n, 0.0, 1.0);
  const std::vector<double> times = Grid(0.0, 1.0, 100);
  for (const IntegratorKind kind : AllKinds()) {
    long calls = 0, mallocs_at_10 = 0, mallocs_at_last = 0;
    auto f = [&](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
      if (++calls == 10) mallocs_at_10 = g_mallocs.load();
      mallocs_at_last = g_mallocs.load();
      for (int i = 0; i < n; ++i) {
        const double left = i > 0 ? y[i - 1] : 0.0, right = i + 1 < n ? y[i + 1] : 0.0;
        ydot[i] = 1e3 * (left - 2.0 * y[i] + right) - y[i] * y[i] * y[i];
      }
      return true;
    };
    const IntegrationOutcome o = cdpm::Integrate(
        f, 0.0, y0, times, [](double, const VectorXd&) { return true; }, Options(kind, 1e-6, 1e-9, 1e-4),
        &pattern);
    INFO(cdpm::ToString(kind) << ": " << o.message << " rhs " << o.stats.rhs_evals << " jac "
                              << o.stats.jac_evals);
    REQUIRE(o.ok());
    CHECK(calls > 100);
    if (Implicit(kind)) {
      CHECK(o.stats.jac_evals > 1);
    }
    CHECK(mallocs_at_last - mallocs_at_10 == 0);
  }
}

TEST_CASE("the coupled system's RHS and analytic Jacobian do not allocate", "[dynamics]") {
  // FAST 50 m (rigid body, six cables) with every effect the kernels evaluate, and a pulley on
  // every cable: after a first call, repeated RHS and Jacobian evaluations allocate nothing.
  cdpm::Case c = cdpm::LoadCase(std::string(CDPM_DATA_DIR) + "/fast50m.yaml");
  c.effects.cable.cable_damping = {true, 100.0};
  c.effects.cable.pulley.listed = true;
  c.effects.cable.pulley.radius = 0.1;
  c.effects.transport_terms = {true, true};
  for (const cdpm::Scheme scheme : {cdpm::Scheme::kDu2012, cdpm::Scheme::kLumped}) {
    cdpm::DynamicOptions o;
    o.nodes = 9;
    o.scheme = scheme;
    const cdpm::CableSystem sys(
        c, cdpm::MakeLengthSchedule(c, cdpm::InitialLengths(c, cdpm::CableModel::kCatenary)), o);
    cdpm::CableSystem::Workspace ws = sys.MakeWorkspace();
    bool ok = false;
    std::string msg;
    VectorXd y = cdpm::test::SolvedState(
        sys.SolveEquilibrium(0.0, cdpm::Pose::FromVector(c.end_effector.pose)), &ok, &msg);
    REQUIRE(ok);
    for (int j = 0; j < sys.num_cables(); ++j) y(sys.node_offset(j) + 3) = 0.01;  // moving nodes
    VectorXd f(sys.size());
    std::vector<double> values(static_cast<size_t>(sys.JacobianPattern().nonZeros()));
    REQUIRE(sys.EvalRhs(0.5, y, f, ws));
    REQUIRE(sys.EvalJacobian(0.5, y, values.data(), ws));
    const long before = g_mallocs.load();
    for (int k = 0; k < 10; ++k) {
      REQUIRE(sys.EvalRhs(0.5 + 0.01 * k, y, f, ws));
      REQUIRE(sys.EvalJacobian(0.5 + 0.01 * k, y, values.data(), ws));
    }
    CHECK(g_mallocs.load() - before == 0);
  }
}
#endif

TEST_CASE("arkode_imex refuses half a split", "[dynamics]") {
  // With only one part given, the other would be all of f: f counted twice.
  const Eigen::SparseMatrix<double> pattern = Dense(1);
  IntegratorOptions o = Options(IntegratorKind::kArkodeImex, 1e-6, 1e-9, 0);
  o.explicit_part = [](double, const Ref<const VectorXd>& y, Ref<VectorXd> ydot) {
    ydot = -y;
    return true;
  };
  const Run r = Integrate(Decay, 0.0, VectorXd::Ones(1), Grid(0.0, 1.0, 4), o, &pattern);
  CHECK(r.outcome.reason == Reason::kInvalidInput);
  CHECK_THAT(r.outcome.message, Catch::Contains("explicit_part and implicit_part"));
  CHECK(r.rhs_calls == 0);
}

// Per-pose workspace criteria. The straight and parabolic kernels are templates on the number
// of cables N and the degrees of freedom D so that the common layouts (four cables on a point
// mass, six on a rigid body) run on fixed-size Eigen types; other sizes use dynamic sizes with
// fixed maximum storage. Nothing here allocates on the heap per pose.
#include "cdpm/workspace/pose_evaluator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "cdpm/cables/strain_limit.hpp"
#include "cdpm/core/error.hpp"
#include "cdpm/statics/tension_distribution.hpp"
#include "small_linear.hpp"

namespace cdpm {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

const char* ToString(WorkspaceModel m) {
  switch (m) {
    case WorkspaceModel::kStraight:
      return "straight";
    case WorkspaceModel::kStraightPayload:
      return "straight_payload";
    case WorkspaceModel::kParabolic:
      return "parabolic";
    case WorkspaceModel::kCatenary:
      return "catenary";
  }
  return "unknown";
}

std::optional<WorkspaceModel> WorkspaceModelFromString(const std::string& s) {
  for (const WorkspaceModel m : {WorkspaceModel::kStraight, WorkspaceModel::kStraightPayload,
                                 WorkspaceModel::kParabolic, WorkspaceModel::kCatenary}) {
    if (s == ToString(m)) return m;
  }
  return std::nullopt;
}

std::vector<WorkspaceModel> WorkspaceModelsOf(const Workspace& w) {
  std::vector<WorkspaceModel> models;
  for (const std::string& name : w.models) {
    const std::optional<WorkspaceModel> m = WorkspaceModelFromString(name);
    CDPM_DEMAND(m.has_value(), "unvalidated workspace model " + name);
    models.push_back(*m);
  }
  if (models.empty()) models.push_back(*WorkspaceModelFromString(ToString(w.cable_model)));
  return models;
}

const char* ToString(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return "ok";
    case PoseStatus::kSlack:
      return "slack";
    case PoseStatus::kOutOfRange:
      return "out_of_range";
    case PoseStatus::kNoSolution:
      return "no_solution";
    case PoseStatus::kSolverFailure:
      return "solver_failure";
    case PoseStatus::kOverStrained:
      return "over_strained";
  }
  return "unknown";
}

// ---------------------------------------------------------------- existence of a distribution

bool TensionsFeasible(const Eigen::Ref<const Eigen::MatrixXd>& A,
                      const Eigen::Ref<const Eigen::VectorXd>& tau, double t_min, double t_max) {
  const Eigen::Index D = A.rows(), n = A.cols();
  if ((tau.array() > t_min).all() && (tau.array() <= t_max).all()) return true;
  if (n == D + 1 && D <= 6 && n <= kMaxWorkspaceCables) {
    // The solutions are tau + t v, v spanning the null space of A: v = e_k - A^T (A A^T)^-1 A e_k
    // for the k whose projection is largest. Each bound cuts the line at one t.
    using MatD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
    using MatDN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, kMaxWorkspaceCables>;
    using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWorkspaceCables, 1>;
    const MatD M = A * A.transpose();
    const Eigen::LDLT<MatD> ldlt(M);
    const MatDN MA = ldlt.solve(MatDN(A));
    Eigen::Index k = 0;
    double best = -1.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const double pj = 1.0 - A.col(j).dot(MA.col(j));
      if (pj > best) {
        best = pj;
        k = j;
      }
    }
    if (!(best > 1e-12)) return false;  // A has rank < D: no redundancy to use
    VecN v = -A.transpose() * MA.col(k);
    v(k) += 1.0;
    v /= v.cwiseAbs().maxCoeff();
    double lo = -kInf, hi = kInf;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (std::abs(v(j)) <= 1e-12) {
        if (!(tau(j) > t_min && tau(j) <= t_max)) return false;
        continue;
      }
      const double a = (t_min - tau(j)) / v(j);  // tau_j + t v_j = t_min
      const double b = (t_max - tau(j)) / v(j);  // tau_j + t v_j = t_max
      if (v(j) > 0.0) {
        lo = std::max(lo, a);
        hi = std::min(hi, b);
      } else {
        hi = std::min(hi, a);
        lo = std::max(lo, b);
      }
    }
    return lo < hi;  // lower bounds strict (tension > t_min): an empty or single-point set fails
  }
  const Eigen::VectorXd F = A * tau;
  return DistributeTensions(A, F, DistributionMethod::kBounded, t_min, t_max).feasible;
}

// ---------------------------------------------------------------- the immutable model

struct PoseEvaluator::Data {
  WorkspaceModel model = WorkspaceModel::kStraight;
  int n = 0, D = 3;
  bool point_mass = true;
  bool orientation_fixed = true;
  Eigen::Matrix3d R_fixed = Eigen::Matrix3d::Identity();
  std::array<Eigen::Vector3d, kMaxWorkspaceCables> anchor{}, attachment_B{}, r_fixed{};
  std::array<double, kMaxWorkspaceCables> EA{}, rho{}, extra{}, cap{}, strain_limit{};
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();  // m/s^2
  double g = 0.0;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Vector6d load = Vector6d::Zero();  // LoadWrench without the weight's moment
  // end_effector.com and the weight m g (rigid body): the weight's moment (R com) x m g about
  // the origin is added per pose (Demand).
  Eigen::Vector3d com_B = Eigen::Vector3d::Zero(), weight_W = Eigen::Vector3d::Zero();
  double geometric = 0.0;
  double t_min = 0.0;
  std::optional<double> eta0;
  bool has_cap = false;
  bool stiffness = true;
  std::optional<double> k_min;
  std::optional<Eigen::Vector3d> k_dir;
  std::unique_ptr<CatenaryInverseStatics> catenary;
};

namespace {

using Data = PoseEvaluator::Data;

// Stiffness value of a D x D stiffness matrix (docs/tools.md, Criteria: smallest eigenvalue of
// the translational part, or 1 / (d^T C d) along the chosen direction).
template <int D>
double StiffnessValue(const Data& d, const Eigen::Matrix<double, D, D>& K) {
  const Eigen::Matrix<double, D, D> S = 0.5 * (K + K.transpose());
  Eigen::Matrix3d Kt;
  if constexpr (D == 3) {
    Kt = S;
  } else {
    const Eigen::LLT<Eigen::Matrix3d> rot(S.template bottomRightCorner<3, 3>());
    if (rot.info() != Eigen::Success) return kNaN;
    Kt = S.template topLeftCorner<3, 3>() -
         S.template topRightCorner<3, 3>() * rot.solve(S.template bottomLeftCorner<3, 3>());
    Kt = 0.5 * (Kt + Kt.transpose()).eval();
  }
  const double kmin = internal::SmallestEigenvalueSym3(Kt);
  if (!d.k_dir || !(kmin > 0.0)) return kmin;
  const Eigen::LLT<Eigen::Matrix3d> llt(Kt);
  return 1.0 / d.k_dir->dot(llt.solve(*d.k_dir));
}

// Adds cable j's stiffness to K: J^T K3 J, J = [I, -[r x]], plus the rigid body's moment term.
template <int D>
void AddCableStiffness(Eigen::Matrix<double, D, D>& K, const Eigen::Matrix3d& K3, const Eigen::Vector3d& r,
                       const Eigen::Vector3d& f_B, double geometric) {
  K.template topLeftCorner<3, 3>() += K3;
  if constexpr (D == 6) {
    const Eigen::Matrix3d Sr = Skew(r);
    const Eigen::Matrix3d K3Sr = K3 * Sr;
    K.template topRightCorner<3, 3>() -= K3Sr;
    K.template bottomLeftCorner<3, 3>() += Sr * K3;  // (-[r x])^T = [r x]
    K.template bottomRightCorner<3, 3>() -= Sr * K3Sr;
    K.template bottomRightCorner<3, 3>() -= geometric * Skew(f_B) * Sr;
  }
}

// Adds the weight's moment-arm term at the centre of mass r_c = R com (as CalcStiffness).
template <int D>
void AddWeightStiffness(Eigen::Matrix<double, D, D>& K, const Data& d, const Eigen::Vector3d& r_c) {
  if constexpr (D == 6) K.template bottomRightCorner<3, 3>() -= d.geometric * Skew(d.weight_W) * Skew(r_c);
}

// Common tail: tension statistics, eta, pass flags.
void Finish(const Data& d, const double* tau, const double* peak, PoseResult& out) {
  const int n = d.n;
  double tmin = kInf, tmax = -kInf, pmax = -kInf;
  bool caps_ok = true;
  for (int j = 0; j < n; ++j) {
    out.tensions[j] = tau[j];
    tmin = std::min(tmin, tau[j]);
    tmax = std::max(tmax, tau[j]);
    pmax = std::max(pmax, peak[j]);
    caps_ok = caps_ok && peak[j] <= d.cap[j];
  }
  out.tension_min = tmin;
  out.tension_max = tmax;
  out.tension_peak = pmax;
  out.eta = tmin > 0.0 ? tmax / tmin : kInf;
  std::uint8_t passed = 0;
  if (tmin > d.t_min) passed |= kPassMinTension;
  if (!d.eta0 || (tmin > 0.0 && out.eta <= *d.eta0)) passed |= kPassTensionRatio;
  if (!d.has_cap || caps_ok) passed |= kPassMaxTension;
  if (!d.k_min || out.stiffness >= *d.k_min) passed |= kPassStiffness;
  out.passed = passed;
  out.pass = passed == (kPassMinTension | kPassTensionRatio | kPassMaxTension | kPassStiffness) ? 1 : 0;
  // The strain criterion of every tool: a cable beyond its limit is not a solution.
  for (int j = 0; j < n; ++j) {
    if (peak[j] > 0.0 && !(StrainAt(peak[j], d.EA[j]) <= d.strain_limit[j])) {
      out.status = PoseStatus::kOverStrained;
      out.feasible = 0;
      out.passed = 0;
      out.pass = 0;
      break;
    }
  }
}

void Unsolved(const Data& d, PoseStatus status, PoseResult& out) {
  for (int j = 0; j < d.n; ++j) out.tensions[j] = kNaN;
  out.tension_min = out.tension_max = out.tension_peak = out.eta = out.stiffness = kNaN;
  out.status = status;
  out.feasible = 0;
  out.passed = 0;
  out.pass = 0;
}

template <int N, int D>
struct Kernel {
  static constexpr int NMax = N == Eigen::Dynamic ? kMaxWorkspaceCables : N;
  using MatA = Eigen::Matrix<double, D, N, 0, D, NMax>;
  using VecN = Eigen::Matrix<double, N, 1, 0, NMax, 1>;
  using VecD = Eigen::Matrix<double, D, 1>;
  using MatDD = Eigen::Matrix<double, D, D>;

  struct Geometry {
    MatA A;
    VecN chord;
    std::array<Eigen::Vector3d, NMax> r;
    Eigen::Vector3d r_c = Eigen::Vector3d::Zero();  // the centre of mass's arm, world
  };

  static void MakeGeometry(const Data& d, const Vector6d& q, Geometry& g) {
    const int n = d.n;
    g.A.resize(D, n);
    g.chord.resize(n);
    const Eigen::Vector3d p = q.head<3>();
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if constexpr (D == 6) {
      if (!d.orientation_fixed) R = RotationFromEulerXYZ(q.tail<3>());
    }
    for (int j = 0; j < n; ++j) {
      Eigen::Vector3d r = Eigen::Vector3d::Zero();
      if constexpr (D == 6) r = d.orientation_fixed ? d.r_fixed[j] : Eigen::Vector3d(R * d.attachment_B[j]);
      const Eigen::Vector3d v = d.anchor[j] - p - r;
      const double c = v.norm();
      const Eigen::Vector3d u = v * (1.0 / c);
      g.A.col(j).template head<3>() = u;
      if constexpr (D == 6) g.A.col(j).template tail<3>() = r.cross(u);
      g.chord(j) = c;
      g.r[j] = r;
    }
    if constexpr (D == 6)
      g.r_c = d.orientation_fixed ? Eigen::Vector3d(d.R_fixed * d.com_B) : Eigen::Vector3d(R * d.com_B);
  }

  // Least 2-norm tensions tau = A^+ F through the D x D normal matrix (n > D) or the square
  // solve (n == D); false when the cables cannot balance F.
  struct LeastNorm {
    Eigen::LLT<MatDD> llt;
    Eigen::PartialPivLU<MatDD> lu;
    MatDD M;  // A A^T, or its inverse for D = 3 (adjugate)
    bool square = false;
    bool ok = false;
    static constexpr bool kCanBeSquare = N == D || N == Eigen::Dynamic;
    void Factor(const MatA& A) {
      square = A.cols() == D;
      if (square) {
        if constexpr (kCanBeSquare) {
          lu.compute(MatDD(A));
          ok = std::abs(lu.determinant()) > 0.0;
        }
      } else if (A.cols() > D) {
        M = A * A.transpose();
        if constexpr (D == 3) {
          MatDD inv;
          ok = internal::Inverse3(M, inv);
          M = inv;  // (A A^T)^-1 from here on
        } else {
          llt.compute(M);
          ok = llt.info() == Eigen::Success;
        }
      } else {
        ok = false;
      }
    }
    bool Solve(const MatA& A, const VecD& F, VecN& tau) const {
      if (!ok) return false;
      if (square) {
        if constexpr (kCanBeSquare) tau = lu.solve(F);
        // A square A may be singular to working precision although its LU completed.
        return tau.allFinite() && (A * tau - F).norm() <= 1e-9 * std::max(F.norm(), 1.0);
      }
      VecD lambda;
      if constexpr (D == 3) {
        lambda = M * F;
      } else {
        lambda = llt.solve(F);
      }
      tau = A.transpose() * lambda;  // exactly A^+ F when A A^T is regular
      return tau.allFinite();
    }
  };

  // The load the cables balance: gravity (its moment at the centre of mass arm r_c) and the
  // external wrench.
  static VecD Demand(const Data& d, const Eigen::Vector3d& r_c) {
    VecD F = -d.load.template head<D>();
    if constexpr (D == 6) F.template tail<3>() -= r_c.cross(d.weight_W);
    return F;
  }

  static bool Feasible(const Data& d, const MatA& A, const VecN& tau) {
    if (tau.minCoeff() > d.t_min) return true;
    return TensionsFeasible(A, tau, d.t_min, kInf);
  }

  // Straight cables: Yao Eqs. 12-14, F with (kStraight) or without (kStraightPayload) Eq. 13's
  // cable weight.
  static void Straight(const Data& d, const Vector6d& q, PoseResult& out, PoseScratch*) {
    const int n = d.n;
    Geometry g;
    MakeGeometry(d, q, g);
    VecD F = Demand(d, g.r_c);
    if (d.model == WorkspaceModel::kStraight) {
      double mass = 0.0;
      for (int j = 0; j < n; ++j) mass += d.rho[j] * g.chord(j);
      F.template head<3>() -= mass * d.gravity;  // Eq. 13: the cables' weight at the end-effector
    }
    LeastNorm ln;
    ln.Factor(g.A);
    VecN tau(n);
    if (!ln.Solve(g.A, F, tau)) return Unsolved(d, PoseStatus::kOutOfRange, out);
    out.iterations = 0;
    out.status = tau.minCoeff() > 0.0 ? PoseStatus::kOk : PoseStatus::kSlack;
    out.feasible = Feasible(d, g.A, tau) ? 1 : 0;
    out.stiffness = kNaN;
    if (d.stiffness && out.status == PoseStatus::kOk) {
      MatDD K = MatDD::Zero();
      if constexpr (D == 3) {
        // Point mass: K = sum (k_axial - g t/c) u u^T + (g t/c) I, accumulated as the six
        // distinct scalars (the Matrix3d temporaries of the general path stalled on
        // store-to-load forwarding; measured: docs/benchmarks.md, "Code history").
        double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0, iso = 0;
        for (int j = 0; j < n; ++j) {
          const double c = g.chord(j), t = tau(j), EA = d.EA[j];
          const double k_axial = d.extra[j] == 0.0
                                     ? (EA + t) / c
                                     : EA / (StraightLengthAtTension(c, t, EA) + d.extra[j] * (1.0 + t / EA));
          const double kg = d.geometric * t / c, a = k_axial - kg;
          const double ux = g.A(0, j), uy = g.A(1, j), uz = g.A(2, j);
          xx += a * ux * ux;
          yy += a * uy * uy;
          zz += a * uz * uz;
          xy += a * ux * uy;
          xz += a * ux * uz;
          yz += a * uy * uz;
          iso += kg;
        }
        K << xx + iso, xy, xz, xy, yy + iso, yz, xz, yz, zz + iso;
      } else {
        for (int j = 0; j < n; ++j) {
          const double c = g.chord(j), t = tau(j), EA = d.EA[j];
          // EA / L_f with L_f = c EA / (EA + t) (Yao Eqs. 18-20), the extra length in series.
          const double k_axial = d.extra[j] == 0.0
                                     ? (EA + t) / c
                                     : EA / (StraightLengthAtTension(c, t, EA) + d.extra[j] * (1.0 + t / EA));
          const Eigen::Vector3d u = g.A.col(j).template head<3>();
          const Eigen::Matrix3d uu = u * u.transpose();
          Eigen::Matrix3d K3 = k_axial * uu;
          if (d.geometric != 0.0) K3 += d.geometric * (t / c) * (Eigen::Matrix3d::Identity() - uu);
          AddCableStiffness<D>(K, K3, g.r[j], t * u, d.geometric);
        }
      }
      AddWeightStiffness<D>(K, d, g.r_c);
      out.stiffness = StiffnessValue<D>(d, K);
    }
    Finish(d, tau.data(), tau.data(), out);
  }

  // Yao's parabolic algorithm (Eqs. 1-14): iterate the parabola lengths l_i in F (Eq. 13).
  static void Parabolic(const Data& d, const Vector6d& q, PoseResult& out, PoseScratch*) {
    const int n = d.n;
    Geometry g;
    MakeGeometry(d, q, g);
    LeastNorm ln;
    ln.Factor(g.A);
    const VecD F0 = Demand(d, g.r_c);
    VecN l = g.chord, tau(n), peak(n);
    std::array<double, NMax> X{}, Z{};
    for (int j = 0; j < n; ++j) {
      const Eigen::Vector3d v = g.chord(j) * g.A.col(j).template head<3>();  // attachment -> anchor
      Z[j] = v.dot(d.up);  // Yao's Z: drop from the tower top to the end-effector
      X[j] = std::sqrt(std::max(0.0, g.chord(j) * g.chord(j) - Z[j] * Z[j]));
    }
    int it = 0;
    bool converged = false;
    for (; it < 100 && !converged; ++it) {
      VecD F = F0;
      double mass = 0.0;
      for (int j = 0; j < n; ++j) mass += d.rho[j] * l(j);
      F.template head<3>() -= mass * d.gravity;
      if (!ln.Solve(g.A, F, tau)) return Unsolved(d, PoseStatus::kOutOfRange, out);
      if (!(tau.minCoeff() > 0.0)) break;  // slack: no parabola; report the distribution as is
      double change = 0.0;
      for (int j = 0; j < n; ++j) {
        const double c = g.chord(j), x = X[j], sigma = tau(j);
        if (!(x > 1e-9 * c)) return Unsolved(d, PoseStatus::kOutOfRange, out);
        const double qh = d.rho[j] * d.g * l(j) / x;  // Eq. 2: load per horizontal metre
        // Eqs. 7-8 for H: sigma^2 = H^2 + (q X / 2 - H Z / X)^2, the larger (taut) root.
        const double c2x2 = c * c / (x * x);
        const double disc = 4.0 * c2x2 * sigma * sigma - qh * qh * x * x;
        if (!(disc >= 0.0)) return Unsolved(d, PoseStatus::kOutOfRange, out);
        const double H = (qh * Z[j] + std::sqrt(disc)) / (2.0 * c2x2);
        if (!(H > 0.0)) return Unsolved(d, PoseStatus::kOutOfRange, out);
        const double f = qh * x * x / (8.0 * H);                                // Eq. 4
        const double l_new = c + 8.0 * f * f * x * x / (3.0 * c * c * c);       // Eq. 6 (docs/models.md)
        peak(j) = std::max(sigma, std::hypot(H, 0.5 * qh * x + H * Z[j] / x));  // tower end
        change = std::max(change, std::abs(l_new - l(j)) / c);
        l(j) = l_new;
      }
      converged = change <= 1e-14;
    }
    out.iterations = it;
    out.status = tau.minCoeff() > 0.0 ? PoseStatus::kOk : PoseStatus::kSlack;
    if (out.status == PoseStatus::kOk && !converged) return Unsolved(d, PoseStatus::kSolverFailure, out);
    if (out.status == PoseStatus::kSlack) peak = tau;
    out.feasible = Feasible(d, g.A, tau) ? 1 : 0;
    out.stiffness = kNaN;
    if (d.stiffness && out.status == PoseStatus::kOk) {
      MatDD K = MatDD::Zero();
      for (int j = 0; j < n; ++j) {
        const double c = g.chord(j), t = tau(j);
        const Eigen::Vector3d u = g.A.col(j).template head<3>();
        const Eigen::Matrix3d uu = u * u.transpose();
        const Eigen::Matrix3d K3 =
            (d.EA[j] / l(j)) * uu + d.geometric * (t / c) * (Eigen::Matrix3d::Identity() - uu);
        AddCableStiffness<D>(K, K3, g.r[j], t * u, d.geometric);
      }
      AddWeightStiffness<D>(K, d, g.r_c);
      out.stiffness = StiffnessValue<D>(d, K);
    }
    Finish(d, tau.data(), peak.data(), out);
  }

  // Sag-consistent elastic catenaries (CatenaryInverseStatics).
  static void Catenary(const Data& d, const Vector6d& q, PoseResult& out, PoseScratch* scratch) {
    const int n = d.n;
    Pose pose;
    pose.p_W = q.head<3>();
    if constexpr (D == 6) pose.R_WB = d.orientation_fixed ? d.R_fixed : RotationFromEulerXYZ(q.tail<3>());
    CatenaryStaticsResult& res = scratch->catenary;
    d.catenary->Solve(pose, res);
    out.iterations = res.iterations;
    switch (res.status) {
      case StaticsStatus::kOk:
        break;
      case StaticsStatus::kInfeasible:
        return Unsolved(d, PoseStatus::kNoSolution, out);
      case StaticsStatus::kNoConvergence:
      case StaticsStatus::kCableFailure:
        return Unsolved(d, PoseStatus::kSolverFailure, out);
      case StaticsStatus::kOverStrained:
        return Unsolved(d, PoseStatus::kOverStrained, out);
    }
    VecN tau(n), peak(n);
    MatA AB(D, n);
    MatDD K = MatDD::Zero();
    for (int j = 0; j < n; ++j) {
      const CableSolution& cs = res.cables[j];
      tau(j) = cs.tension_B;
      peak(j) = std::max(cs.tension_A, cs.tension_B);  // the tension is largest at an end
      Eigen::Vector3d r = Eigen::Vector3d::Zero();
      if constexpr (D == 6) r = pose.R_WB * d.attachment_B[j];
      const Eigen::Vector3d fhat = cs.f_B / cs.tension_B;
      AB.col(j).template head<3>() = fhat;
      if constexpr (D == 6) AB.col(j).template tail<3>() = r.cross(fhat);
      if (d.stiffness) {
        // As CalcStiffness: K_elastic = K_B - (tau / c)(I - u u^T), plus factor times that lateral
        // part (u along the chord).
        const Eigen::Vector3d u = (d.anchor[j] - pose.p_W - r) / cs.chord;
        const Eigen::Matrix3d lateral =
            (cs.tension_B / cs.chord) * (Eigen::Matrix3d::Identity() - u * u.transpose());
        const Eigen::Matrix3d K3 = cs.K_B + (d.geometric - 1.0) * lateral;
        AddCableStiffness<D>(K, K3, r, cs.f_B, d.geometric);
      }
    }
    out.status = tau.minCoeff() > 0.0 ? PoseStatus::kOk : PoseStatus::kSlack;
    out.feasible = Feasible(d, AB, tau) ? 1 : 0;
    if constexpr (D == 6) AddWeightStiffness<D>(K, d, Eigen::Vector3d(pose.R_WB * d.com_B));
    out.stiffness = d.stiffness ? StiffnessValue<D>(d, K) : kNaN;
    Finish(d, tau.data(), peak.data(), out);
  }

  static void Run(const Data& d, const Vector6d& q, PoseResult& out, PoseScratch* scratch) {
    switch (d.model) {
      case WorkspaceModel::kStraight:
      case WorkspaceModel::kStraightPayload:
        return Straight(d, q, out, scratch);
      case WorkspaceModel::kParabolic:
        return Parabolic(d, q, out, scratch);
      case WorkspaceModel::kCatenary:
        return Catenary(d, q, out, scratch);
    }
  }
};

}  // namespace

PoseEvaluator::PoseEvaluator(const Case& c, WorkspaceModel model, bool stiffness) : model_(model) {
  n_ = c.num_cables();
  dof_ = c.dof();
  if (n_ > kMaxWorkspaceCables) {
    throw Error(c.path, 0, "cables",
                "at most " + std::to_string(kMaxWorkspaceCables) + " cables for the workspace tools",
                std::to_string(n_));
  }
  if (n_ < dof_) {
    throw Error(
        c.path, 0, "cables",
        "at least as many cables as degrees of freedom (" + std::to_string(dof_) + ") for a workspace",
        std::to_string(n_));
  }
  auto d = std::make_shared<Data>();
  d->model = model;
  d->n = n_;
  d->D = dof_;
  d->point_mass = c.end_effector.type == EndEffectorType::kPointMass;
  const Workspace& w = c.workspace;
  d->orientation_fixed = w.orientation_fixed || d->point_mass;
  d->R_fixed = RotationFromEulerXYZ(c.end_effector.pose.tail<3>());
  const CableModel cm = model == WorkspaceModel::kCatenary ? CableModel::kCatenary : CableModel::kStraight;
  const StaticSettings s = StaticSettingsFromCase(c, cm);
  const WorkspaceCriteria& cr = w.criteria;
  for (int j = 0; j < n_; ++j) {
    const CableType& t = c.type_of(j);
    d->anchor[j] = c.cables[j].anchor_W;
    d->attachment_B[j] = d->point_mass ? Eigen::Vector3d::Zero() : c.cables[j].attachment_B;
    d->r_fixed[j] = d->R_fixed * d->attachment_B[j];
    d->EA[j] = t.EA;
    d->rho[j] = t.rho;
    d->extra[j] = s.extra_length[j];
    double cap = kInf;
    if (cr.max_tension) cap = std::min(cap, *cr.max_tension);
    if (cr.safety_factor && t.breaking_load) cap = std::min(cap, *t.breaking_load / *cr.safety_factor);
    d->cap[j] = cap;
    d->strain_limit[j] = StrainLimit(t);
  }
  d->gravity = c.gravity;
  d->g = c.gravity.norm();
  d->up = d->g > 0.0 ? Eigen::Vector3d(-c.gravity / d->g) : Eigen::Vector3d::UnitZ();
  d->load = LoadWrench(c, s, Pose{});
  d->load.tail<3>() -= WeightMoment(c, Eigen::Matrix3d::Identity());  // Demand adds it per pose
  if (!d->point_mass) {
    d->com_B = c.end_effector.com_B;
    d->weight_W = c.end_effector.mass * c.gravity;
  }
  d->geometric = s.geometric_factor;
  d->t_min = cr.min_tension.value_or(0.0);
  d->eta0 = cr.max_tension_ratio;
  d->has_cap = cr.max_tension.has_value() || cr.safety_factor.has_value();
  d->k_min = cr.min_stiffness;
  d->k_dir = cr.stiffness_direction;
  d->stiffness = stiffness || cr.min_stiffness.has_value();
  if (model == WorkspaceModel::kCatenary) d->catenary = std::make_unique<CatenaryInverseStatics>(c, s);
  data_ = d;

  if (dof_ == 3) {
    kernel_ = n_ == 4 ? &Kernel<4, 3>::Run : &Kernel<Eigen::Dynamic, 3>::Run;
  } else {
    kernel_ = n_ == 6 ? &Kernel<6, 6>::Run : &Kernel<Eigen::Dynamic, 6>::Run;
  }
}

void PoseEvaluator::Evaluate(const Vector6d& q, PoseResult& out, PoseScratch& scratch) const {
  out = PoseResult{};
  kernel_(*data_, q, out, &scratch);
}

void PoseEvaluator::Evaluate(const Vector6d& q, PoseResult& out) const {
  if (model_ == WorkspaceModel::kCatenary) {
    PoseScratch scratch;
    Evaluate(q, out, scratch);
    return;
  }
  out = PoseResult{};
  kernel_(*data_, q, out, nullptr);  // the straight and parabolic kernels use no scratch
}

}  // namespace cdpm

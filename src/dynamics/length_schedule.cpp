#include "cdpm/dynamics/length_schedule.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cdpm/core/error.hpp"
#include "cdpm/statics/inverse_statics.hpp"

namespace cdpm {

LengthSchedule::LengthSchedule(Eigen::VectorXd t, Eigen::MatrixXd L)
    : t_(std::move(t)), L_(std::move(L)), offset_(Eigen::VectorXd::Zero(L_.cols())) {
  CDPM_DEMAND(t_.size() == L_.rows() && t_.size() >= 1, "LengthSchedule: knots and values differ in size");
  const Eigen::Index K = t_.size();
  slope_ = Eigen::MatrixXd::Zero(K, L_.cols());
  if (K < 2) return;
  // Slopes: one-sided at the ends, weighted central differences inside (non-uniform knots).
  for (Eigen::Index k = 0; k < K; ++k) {
    if (k == 0) {
      slope_.row(k) = (L_.row(1) - L_.row(0)) / (t_(1) - t_(0));
    } else if (k == K - 1) {
      slope_.row(k) = (L_.row(k) - L_.row(k - 1)) / (t_(k) - t_(k - 1));
    } else {
      const double h0 = t_(k) - t_(k - 1), h1 = t_(k + 1) - t_(k);
      const Eigen::RowVectorXd d0 = (L_.row(k) - L_.row(k - 1)) / h0;
      const Eigen::RowVectorXd d1 = (L_.row(k + 1) - L_.row(k)) / h1;
      slope_.row(k) = (h1 * d0 + h0 * d1) / (h0 + h1);
    }
  }
}

void LengthSchedule::AddSine(const SineDrive& s) { sines_.push_back(s); }
void LengthSchedule::AddOffset(int j, double offset) { offset_(j) += offset; }

void LengthSchedule::Eval(double t, Eigen::Ref<Eigen::VectorXd> L, Eigen::Ref<Eigen::VectorXd> Ld,
                          Eigen::Ref<Eigen::VectorXd> Ldd) const {
  const Eigen::Index K = t_.size();
  if (K == 1 || t <= t_(0)) {
    L = L_.row(0).transpose();
    Ld.setZero();
    Ldd.setZero();
  } else if (t >= t_(K - 1)) {
    L = L_.row(K - 1).transpose();
    Ld.setZero();
    Ldd.setZero();
  } else {
    const Eigen::Index k = std::upper_bound(t_.data(), t_.data() + K, t) - t_.data() - 1;
    const double h = t_(k + 1) - t_(k), s = (t - t_(k)) / h;
    const double s2 = s * s, s3 = s2 * s;
    // Cubic Hermite basis and its derivatives.
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    const double d00 = (6 * s2 - 6 * s) / h, d10 = 3 * s2 - 4 * s + 1, d01 = (-6 * s2 + 6 * s) / h,
                 d11 = 3 * s2 - 2 * s;
    const double e00 = (12 * s - 6) / (h * h), e10 = (6 * s - 4) / h, e01 = (-12 * s + 6) / (h * h),
                 e11 = (6 * s - 2) / h;
    for (Eigen::Index j = 0; j < L_.cols(); ++j) {
      const double p0 = L_(k, j), p1 = L_(k + 1, j), m0 = slope_(k, j) * h, m1 = slope_(k + 1, j) * h;
      L(j) = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
      Ld(j) = d00 * p0 + d10 * m0 / h + d01 * p1 + d11 * m1 / h;
      Ldd(j) = e00 * p0 + e10 * m0 / h + e01 * p1 + e11 * m1 / h;
    }
  }
  L += offset_;
  for (const SineDrive& s : sines_) {
    const double w = 2.0 * M_PI * s.frequency, arg = w * t + s.phase;
    L(s.cable) += s.amplitude * std::sin(arg);
    Ld(s.cable) += s.amplitude * w * std::cos(arg);
    Ldd(s.cable) -= s.amplitude * w * w * std::sin(arg);
  }
}

Eigen::VectorXd LengthSchedule::At(double t) const {
  Eigen::VectorXd L(L_.cols()), Ld(L_.cols()), Ldd(L_.cols());
  Eval(t, L, Ld, Ldd);
  return L;
}

Eigen::VectorXd InitialLengths(const Case& c, CableModel model) {
  const int n = c.num_cables();
  Eigen::VectorXd L(n);
  bool all_given = true;
  for (int j = 0; j < n; ++j) all_given = all_given && c.cables[j].length.has_value();
  if (!all_given) {
    const Pose pose = c.dof() == 6 ? Pose::FromVector(c.end_effector.pose)
                                   : Pose::FromPosition(c.end_effector.pose.head<3>());
    const StaticsResult r = SolveInverseStatics(c, StaticSettingsFromCase(c, model), pose);
    if (!r.ok()) {
      throw Error(c.path, 0, "end_effector.pose", "a statically feasible pose to derive cable lengths from",
                  r.message);
    }
    L = r.lengths;
  }
  for (int j = 0; j < n; ++j) {
    if (c.cables[j].length) L(j) = *c.cables[j].length;
  }
  return L;
}

LengthSchedule MakeLengthSchedule(const Case& c, const Eigen::VectorXd& L0, double path_dt, double t_end) {
  const int n = c.num_cables();
  std::optional<LengthSchedule> sched;
  switch (c.drive.kind) {
    case Drive::Kind::kLengths:
      sched.emplace(c.drive.lengths.t, c.drive.lengths.L);
      break;
    case Drive::Kind::kPosePath: {
      const auto& wp = c.drive.pose_path.waypoints;
      const double t0 = wp.front().first, t1 = wp.back().first;
      // Knots t0 + k h over the whole path (h as for the whole path, so a run that ends early
      // sees the same lengths), computed only up to three knots past t_end: the Hermite slopes
      // of the last interval used need their neighbours (one more for the rounding of the
      // interval's index). Counted in double before any allocation (a
      // waypoint at 1e7 s asked for 5e8 samples).
      const double K_full = std::max(2.0, std::ceil((t1 - t0) / path_dt) + 1.0);
      const double h = (t1 - t0) / (K_full - 1.0);
      const double K_need =
          t_end < t1 && h > 0.0 ? std::clamp(std::floor((t_end - t0) / h) + 4.0, 2.0, K_full) : K_full;
      if (!(K_need <= static_cast<double>(kMaxPathSamples))) {
        char found[160];
        std::snprintf(found, sizeof found, "%.3g samples (every %.3g s from %.6g s to %.6g s)", K_need,
                      path_dt, t0, std::min(t1, t_end));
        throw Error(c.path, 0, "drive.pose_path",
                    "a path needing at most " + std::to_string(kMaxPathSamples) +
                        " inverse-statics samples up to the end of the run",
                    found);
      }
      const int K = std::max(2, static_cast<int>(K_need));
      const bool whole = K_need == K_full;  // K_full may exceed an int when the run ends early
      Eigen::VectorXd t(K);
      Eigen::MatrixXd L(K, n);
      const StaticSettings s = StaticSettingsFromCase(c, c.drive.pose_path.statics);
      size_t seg = 0;
      for (int k = 0; k < K; ++k) {
        t(k) = (whole && k == K - 1) ? t1 : t0 + k * (t1 - t0) / (K_full - 1.0);
        while (seg + 2 < wp.size() && t(k) > wp[seg + 1].first) ++seg;
        const double a = std::clamp((t(k) - wp[seg].first) / (wp[seg + 1].first - wp[seg].first), 0.0, 1.0);
        const Vector6d q =
            (1.0 - a) * wp[seg].second + a * wp[seg + 1].second;  // straight line (Du Sec. 5.2)
        const Pose pose = c.dof() == 6 ? Pose::FromVector(q) : Pose::FromPosition(q.head<3>());
        const StaticsResult r = SolveInverseStatics(c, s, pose);
        if (!r.ok()) {
          throw Error(c.path, 0, "drive.pose_path", "statically feasible poses along the path",
                      "at t = " + std::to_string(t(k)) + " s: " + r.message);
        }
        L.row(k) = r.lengths.transpose();
      }
      sched.emplace(t, L);
      break;
    }
    case Drive::Kind::kNone:
    case Drive::Kind::kSine: {
      Eigen::VectorXd t(1);
      t(0) = 0.0;
      sched.emplace(t, Eigen::MatrixXd(L0.transpose()));
      for (const SineDrive& s : c.drive.sine) sched->AddSine(s);
      break;
    }
  }
  for (const auto& [j, off] : c.effects.length_offset) sched->AddOffset(j, off);
  return *sched;
}

}  // namespace cdpm

#pragma once
/// @file
/// Deterministic samples of a workspace region (formats.md `workspace.region`): sample i is a
/// pure function of (seed, i), so a sweep gives the same poses however its work is split over
/// threads or MPI ranks.
///
/// A sample is drawn as a point u of the unit cube [0, 1)^k, then mapped onto the region by a
/// measure-preserving map (uniform u gives poses uniform in the region's volume or area, so
/// fractions of samples are fractions of volume or area):
///  - box (3): center + (u - 1/2) * size;
///  - sphere volume (3): r = R u0^(1/3), cos(theta) = 1 - 2 u1, phi = 2 pi u2; surface (2):
///    cos(theta) = 1 - 2 u0, phi = 2 pi u1;
///  - crown (the part of the sphere between the heights z_range): surface (2): z uniform on
///    the band (Archimedes: equal heights cut equal areas), phi = 2 pi u1; volume (3): z from
///    the inverse of the cubic volume CDF, then uniform on that horizontal disc;
///  - cylinder (3, vertical axis through center's x, y; z_range absolute): r = R sqrt(u0),
///    phi = 2 pi u1, z uniform;
///  - orientation ranges (3 more dimensions): each Euler angle uniform in its [min, max].
///
/// Methods for u:
///  - random: counter-based generator, u_d = SplitMix64-finalised hash of (seed, i, d);
///  - sobol: Sobol' points (Joe-Kuo direction numbers) with a digital shift (XOR) derived
///    from the seed (seed 0: no shift);
///  - halton: radical inverses of i + 1 in the bases 2, 3, 5, 7, 11, 13, with a
///    Cranley-Patterson rotation derived from the seed (seed 0: none);
///  - grid: m^k cell centres, m = ceil(N^(1/k)) per dimension (the sample count is rounded up
///    to a full grid); dimensions with an empty range (a fixed angle) get one cell.

#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "cdpm/geometry/pose.hpp"
#include "cdpm/model/case.hpp"

namespace cdpm {

enum class SamplingMethod { kRandom, kSobol, kHalton, kGrid };
const char* ToString(SamplingMethod m);
std::optional<SamplingMethod> SamplingMethodFromString(const std::string& s);

/// The counter-based uniform variate in [0, 1) of (seed, i, dim): 53 random bits.
double HashUniform(std::uint64_t seed, std::uint64_t i, int dim);

/// Radical inverse of i in base b (van der Corput): digits of i mirrored about the point.
double RadicalInverse(std::uint64_t i, int base);

/// Component `dim` (0-based, < kSobolMaxDims) of the i-th Sobol' point, unscrambled, as the
/// 32-bit integer x such that the point is x / 2^32.
std::uint32_t SobolInteger(std::uint64_t i, int dim);
inline constexpr int kSobolMaxDims = 8;

class PoseSampler {
 public:
  /// @param w  the region and orientation (w.sampling, w.samples and w.seed are not used).
  /// @param base_pose  the case pose: its angles are the fixed orientation.
  /// @param requested  number of samples asked for (grid rounds it up).
  /// @throws cdpm::Error for more than 2^62 samples.
  PoseSampler(const Workspace& w, const Vector6d& base_pose, long requested, std::uint64_t seed,
              SamplingMethod method);

  /// Number of samples (the requested one, or the full grid).
  long size() const { return size_; }
  /// Dimensions of the unit cube drawn from (region + varying angles).
  int dimensions() const { return dims_; }
  SamplingMethod method() const { return method_; }

  /// Sample i (0 <= i < size()): [x, y, z, alpha, beta, gamma] (m, rad).
  Vector6d Sample(long i) const;

  /// The unit-cube point of sample i (dimensions() entries of u are written).
  void UnitPoint(long i, double* u) const;

 private:
  Vector6d Map(const double* u) const;

  WorkspaceRegion region_;
  bool orientation_fixed_ = true;
  Eigen::Matrix<double, 2, 3> angle_ranges_;
  Eigen::Vector3d base_angles_;
  std::uint64_t seed_ = 0;
  std::uint64_t key_ = 0;  // the random method's hash key of the seed
  SamplingMethod method_ = SamplingMethod::kRandom;
  int region_dims_ = 0;
  int dims_ = 0;
  long size_ = 0;
  int grid_m_[6] = {1, 1, 1, 1, 1, 1};  // grid: cells per dimension
  std::uint32_t sobol_shift_[kSobolMaxDims] = {};
  double halton_shift_[6] = {};
  double crown_t_[2] = {0.0, 0.0};  // crown: band of z - center.z clipped to the sphere
};

/// Whether p lies in the region (within `tol` metres; a surface region: within tol of the
/// surface and inside the band).
bool RegionContains(const WorkspaceRegion& r, const Eigen::Vector3d& p, double tol);

/// Horizontal distance of p from the region's vertical axis (through center), m. For Yao's
/// crown this is the radius of the horizontal circle of the focal surface through p.
double HorizontalRadius(const WorkspaceRegion& r, const Eigen::Vector3d& p);

/// Largest HorizontalRadius of any point of the region, m (a box: half its xy diagonal).
double MaxHorizontalRadius(const WorkspaceRegion& r);

}  // namespace cdpm

#pragma once
/// @file
/// Pulley geometry (formats.md section 2, effect `pulley`): the cable arrives on a wheel of
/// radius r travelling along the inflow direction a, wraps over it and leaves at the tangent
/// point T towards the next point B of the free span. The wrapped arc is r * beta, beta the
/// angle the cable turns on the wheel (from a to the span's direction).
///
/// Reference: the case's `anchor` is the exit point T at the reference configuration (the
/// free span pointing along e_ref, from the anchor towards the attachment at the case's pose),
/// so that at the reference the pulley changes nothing, and the commanded length L counts the
/// wrapped arc from there: the free length is L - r (beta - beta_ref). Radius 0 is no pulley.
///
/// Fixed pulley (no `axis`): the wheel stays in the plane spanned by a and e_ref, with a the
/// world's up (-g / |g|: cables come up the towers from the winches); B is projected onto that
/// plane to find T (a span leaving the plane is taken to slide sideways on the wheel).
/// Swivel pulley (`axis` given): a is the axis; the wheel turns about the axis line through the
/// entry point (where the cable arrives, fixed) so that its plane contains B.
///
/// Shared by the dynamics (the exit node and the free length follow the first interior node);
/// statics does not use it yet.

#include <Eigen/Core>

namespace cdpm {

class PulleyGeometry {
 public:
  /// @param anchor   exit point at the reference (m, world)
  /// @param e_ref    direction of the free span at the reference (unit, world)
  /// @param inflow   direction the cable travels as it arrives on the wheel (unit, world)
  /// @param swivel   the wheel turns about the inflow axis through the entry point
  PulleyGeometry(double radius, const Eigen::Vector3d& anchor, const Eigen::Vector3d& e_ref,
                 const Eigen::Vector3d& inflow, bool swivel);

  struct Exit {
    Eigen::Vector3d T = Eigen::Vector3d::Zero();  ///< exit (tangent) point, m
    double wrap = 0.0;                            ///< beta, rad, in [0, 2 pi)
    bool outside = true;                          ///< B is outside the wheel (else T is meaningless)
  };
  /// The exit point and wrap angle for a free span towards B (B outside the wheel).
  Exit ExitToward(const Eigen::Vector3d& B) const;

  double radius() const { return r_; }
  double wrap_ref() const { return wrap_ref_; }        ///< beta at the reference, rad
  const Eigen::Vector3d& entry() const { return A_; }  ///< where the cable arrives, m
  bool swivel() const { return swivel_; }
  /// Change of the free length from the reference, -r (beta - beta_ref) (m).
  double FreeLengthChange(const Exit& e) const { return -r_ * (e.wrap - wrap_ref_); }

 private:
  double r_ = 0.0, wrap_ref_ = 0.0;
  bool swivel_ = false;
  Eigen::Vector3d a_, n_ref_, C_ref_, A_;
};

}  // namespace cdpm

#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace defrecon {

// A 2D thin-plate-spline warp W: P -> image:
//   W(p) = sum_k a_k rho(|q - q_k|^2) + A (q; 1),  rho(s) = s log s,
// where q = (p - origin) / scale are normalised template coordinates (so the kernel is
// well conditioned whatever the units of P) and q_k the normalised centres. The side
// conditions sum_k a_k = 0 and sum_k a_k q_k^T = 0 hold, so the warp is affine far away and
// reproduces affine maps exactly.
class TpsWarp {
 public:
  // W(p), its Jacobian dW/dp (row r = gradient of component r) and the Hessians of its two
  // components (d^2 W_x / dp^2, d^2 W_y / dp^2), all with respect to p in template units.
  struct Derivatives {
    Eigen::Vector2d value;
    Eigen::Matrix2d jacobian;
    std::array<Eigen::Matrix2d, 2> hessians;
  };

  TpsWarp() = default;
  // `centres` in template units; `kernel_weights` (one row a_k per centre) and `affine`
  // (2 x 3, acting on (q; 1)) act on normalised coordinates.
  TpsWarp(std::vector<Eigen::Vector2d> centres, Eigen::Vector2d origin, double scale,
          Eigen::MatrixX2d kernel_weights, Eigen::Matrix<double, 2, 3> affine);

  Eigen::Vector2d operator()(const Eigen::Vector2d& p) const;
  Eigen::Matrix2d Jacobian(const Eigen::Vector2d& p) const;
  Derivatives Evaluate(const Eigen::Vector2d& p) const;

  const std::vector<Eigen::Vector2d>& centres() const { return centres_; }
  const Eigen::Vector2d& origin() const { return origin_; }
  double scale() const { return scale_; }
  const Eigen::MatrixX2d& kernel_weights() const { return weights_; }
  const Eigen::Matrix<double, 2, 3>& affine() const { return affine_; }
  bool empty() const { return centres_.empty(); }

  // The kernel rho(s) = s log s and its derivatives in s; s is offset by a tiny constant near
  // 0, where rho is finite but log s is not.
  static double Rho(double s);

 private:
  // Evaluate's work; without `second_order` only the Jacobian is filled in (the fold-over
  // test probes ~1000 points per warp and needs nothing else).
  Derivatives Differentiate(const Eigen::Vector2d& p, bool second_order) const;

  std::vector<Eigen::Vector2d> centres_;
  std::vector<Eigen::Vector2d> normalized_centres_;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  double scale_ = 1.0;
  Eigen::MatrixX2d weights_;
  Eigen::Matrix<double, 2, 3> affine_ = Eigen::Matrix<double, 2, 3>::Zero();
};

// A regular grid of centres over a template box: `long_side` centres along the box's longer
// side and as many along the other as keeps the spacing about square (at least 2 each).
struct TpsGrid {
  Eigen::Vector2d box_min = Eigen::Vector2d::Zero();
  Eigen::Vector2d box_max = Eigen::Vector2d::Ones();
  int nx = 2, ny = 2;
  std::vector<Eigen::Vector2d> Centres() const;
};
TpsGrid MakeTpsGrid(const Eigen::Vector2d& box_min, const Eigen::Vector2d& box_max, int long_side);

// How the smoothing weight mu was chosen.
enum class SmoothingMethod { kFixed, kLeaveOneOutCv };
std::string ToString(SmoothingMethod method);

struct TpsFitOptions {
  // mu >= 0: fixed; mu < 0: chosen by the closed-form leave-one-out cross-validation
  // CV(mu) = (1/n) sum |r_i|^2 / (1 - H_ii)^2 over whole decades of [10^min, 10^max], then
  // quarter decades around the best. With many matches CV may pick the lower bound: the
  // grid of centres is then what regularises.
  double mu = -1;
  double log10_mu_min = -9;
  double log10_mu_max = 1;
  // Fails (defrecon::Error) naming the first option out of its range.
  void Check() const;
};

// The least-squares fit: minimises sum_i |W(p_i) - x_i|^2 + n mu E_bend(W), E_bend the
// bending energy sum_kl a_k^T a_l rho(|q_k - q_l|^2) of the normalised spline.
struct TpsFit {
  TpsWarp warp;
  double mu = 0;
  SmoothingMethod method = SmoothingMethod::kFixed;
  double cv_score = 0;            // CV(mu) in px^2 (leave-one-out), also for fixed mu
  std::vector<double> residuals;  // |W(p_i) - x_i| per fitted point, px
};

// Fits the spline with centres `grid` to template points `p` and image points `x` (at least
// 3 non-collinear points). Fails (defrecon::Error) on mismatched or too few points.
TpsFit FitTps(const TpsGrid& grid, const std::vector<Eigen::Vector2d>& p,
              const std::vector<Eigen::Vector2d>& x, const TpsFitOptions& options);

// The same for repeated fits on subsets of fixed template points (robust fitting): their
// kernel values against the centres are computed once, so refits and residuals of every
// point are matrix products.
class TpsDesign {
 public:
  TpsDesign(const TpsGrid& grid, const std::vector<Eigen::Vector2d>& p);
  // Fits to the points `subset` (all when empty) of image points `x` (one per template point).
  TpsFit Fit(const std::vector<Eigen::Vector2d>& x, const std::vector<int>& subset,
             const TpsFitOptions& options) const;
  // |W(p_i) - x_i| for every point, for a warp fitted with this design.
  std::vector<double> Residuals(const TpsWarp& warp, const std::vector<Eigen::Vector2d>& x) const;
  size_t size() const { return static_cast<size_t>(kernel_.rows()); }

 private:
  std::vector<Eigen::Vector2d> centres_;
  Eigen::Vector2d origin_;
  double scale_;
  Eigen::MatrixXd basis_;  // l x (l - 3), the side conditions' null space
  Eigen::LLT<Eigen::MatrixXd> bending_llt_;
  Eigen::MatrixXd kernel_, kernel_basis_, affine_;  // per point: rho to centres, (q; 1)
};

}  // namespace defrecon

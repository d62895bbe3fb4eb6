#include "warp/tps_warp.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>

#include "util/error.h"
#include "util/option_check.h"

namespace defrecon {

namespace {

// rho is finite at 0 but log s is not; offsetting s keeps derivatives finite at a centre.
constexpr double kTinyS = 1e-12;

}  // namespace

void TpsFitOptions::Check() const {
  CheckFinite("TpsFitOptions", "mu", mu);
  CheckFinite("TpsFitOptions", "log10_mu_min", log10_mu_min);
  CheckAtLeast("TpsFitOptions", "log10_mu_max", log10_mu_max, log10_mu_min);
}

double TpsWarp::Rho(double s) { return s <= 0 ? 0.0 : s * std::log(s); }

TpsWarp::TpsWarp(std::vector<Eigen::Vector2d> centres, Eigen::Vector2d origin, double scale,
                 Eigen::MatrixX2d kernel_weights, Eigen::Matrix<double, 2, 3> affine)
    : centres_(std::move(centres)),
      origin_(std::move(origin)),
      scale_(scale),
      weights_(std::move(kernel_weights)),
      affine_(std::move(affine)) {
  if (!(scale_ > 0)) Fail("TpsWarp", "scale", "expected a positive normalisation scale");
  if (static_cast<size_t>(weights_.rows()) != centres_.size())
    Fail("TpsWarp", "kernel_weights", "expected one row per centre");
  normalized_centres_.reserve(centres_.size());
  for (const auto& c : centres_) normalized_centres_.push_back((c - origin_) / scale_);
}

Eigen::Vector2d TpsWarp::operator()(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d q = (p - origin_) / scale_;
  Eigen::Vector2d w = affine_.leftCols<2>() * q + affine_.col(2);
  for (size_t k = 0; k < normalized_centres_.size(); ++k)
    w += Rho((q - normalized_centres_[k]).squaredNorm()) * weights_.row(k).transpose();
  return w;
}

Eigen::Matrix2d TpsWarp::Jacobian(const Eigen::Vector2d& p) const {
  return Differentiate(p, false).jacobian;
}

TpsWarp::Derivatives TpsWarp::Evaluate(const Eigen::Vector2d& p) const {
  return Differentiate(p, true);
}

TpsWarp::Derivatives TpsWarp::Differentiate(const Eigen::Vector2d& p, bool second_order) const {
  const Eigen::Vector2d q = (p - origin_) / scale_;
  Derivatives d;
  d.value = affine_.leftCols<2>() * q + affine_.col(2);
  // In q: J_q = sum a_k grad rho_k^T + A_lin, grad rho = 2 (1 + log s) (q - q_k),
  // Hess rho = 2 (1 + log s) I + (4 / s) (q - q_k)(q - q_k)^T.
  Eigen::Matrix2d jq = affine_.leftCols<2>();
  Eigen::Matrix2d hx = Eigen::Matrix2d::Zero(), hy = Eigen::Matrix2d::Zero();
  for (size_t k = 0; k < normalized_centres_.size(); ++k) {
    const Eigen::Vector2d delta = q - normalized_centres_[k];
    const double s = delta.squaredNorm();
    const Eigen::Vector2d a = weights_.row(k).transpose();
    const double log_s = std::log(s + kTinyS);
    jq += a * (2.0 * (1.0 + log_s) * delta).transpose();
    if (!second_order) continue;
    d.value += Rho(s) * a;
    const Eigen::Matrix2d hess = 2.0 * (1.0 + log_s) * Eigen::Matrix2d::Identity() +
                                 (4.0 / (s + kTinyS)) * delta * delta.transpose();
    hx += a.x() * hess;
    hy += a.y() * hess;
  }
  // Chain rule through q = (p - origin) / scale.
  d.jacobian = jq / scale_;
  d.hessians[0] = hx / (scale_ * scale_);
  d.hessians[1] = hy / (scale_ * scale_);
  return d;
}

std::vector<Eigen::Vector2d> TpsGrid::Centres() const {
  std::vector<Eigen::Vector2d> c;
  c.reserve(static_cast<size_t>(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      c.emplace_back(box_min.x() + (box_max.x() - box_min.x()) * i / (nx - 1),
                     box_min.y() + (box_max.y() - box_min.y()) * j / (ny - 1));
  return c;
}

TpsGrid MakeTpsGrid(const Eigen::Vector2d& box_min, const Eigen::Vector2d& box_max, int long_side) {
  const Eigen::Vector2d size = box_max - box_min;
  if (!(size.x() > 0 && size.y() > 0)) Fail("MakeTpsGrid", "box", "expected a non-empty box");
  long_side = std::max(long_side, 2);
  TpsGrid g;
  g.box_min = box_min;
  g.box_max = box_max;
  const double spacing = std::max(size.x(), size.y()) / (long_side - 1);
  g.nx = std::max(2, static_cast<int>(std::lround(size.x() / spacing)) + 1);
  g.ny = std::max(2, static_cast<int>(std::lround(size.y() / spacing)) + 1);
  return g;
}

std::string ToString(SmoothingMethod method) {
  return method == SmoothingMethod::kFixed ? "fixed" : "leave-one-out-cv";
}

TpsDesign::TpsDesign(const TpsGrid& grid, const std::vector<Eigen::Vector2d>& p)
    : centres_(grid.Centres()),
      origin_(0.5 * (grid.box_min + grid.box_max)),
      scale_(0.5 * (grid.box_max - grid.box_min).maxCoeff()) {
  const int l = static_cast<int>(centres_.size());
  const int n = static_cast<int>(p.size());
  const int nz = l - 3;
  if (!(scale_ > 0) || l < 4) Fail("TpsDesign", "grid", "expected a non-empty box and 4+ centres");
  // Kernel weights a = N z with N an orthonormal basis of the side conditions' null space,
  // so the unknowns theta = (z, affine) are free and the bending energy is z^T R z.
  Eigen::MatrixXd side(l, 3);
  std::vector<Eigen::Vector2d> qc(l);
  for (int k = 0; k < l; ++k) {
    qc[k] = (centres_[k] - origin_) / scale_;
    side.row(k) << qc[k].x(), qc[k].y(), 1.0;
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(side);
  basis_ = (qr.householderQ() * Eigen::MatrixXd::Identity(l, l)).rightCols(nz);
  Eigen::MatrixXd kcc(l, l);
  for (int i = 0; i < l; ++i)
    for (int j = 0; j < l; ++j) kcc(i, j) = TpsWarp::Rho((qc[i] - qc[j]).squaredNorm());
  Eigen::MatrixXd bending = basis_.transpose() * kcc * basis_;
  bending.diagonal().array() += 1e-12 * std::max(bending.trace() / nz, 1e-30);
  bending_llt_.compute(bending);
  if (bending_llt_.info() != Eigen::Success)
    Fail("TpsDesign", "centres", "the bending energy is not definite (duplicate centres?)");

  kernel_.resize(n, l);
  affine_.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d q = (p[i] - origin_) / scale_;
    for (int k = 0; k < l; ++k) kernel_(i, k) = TpsWarp::Rho((q - qc[k]).squaredNorm());
    affine_.row(i) << q.x(), q.y(), 1.0;
  }
  kernel_basis_ = kernel_ * basis_;
}

std::vector<double> TpsDesign::Residuals(const TpsWarp& warp,
                                         const std::vector<Eigen::Vector2d>& x) const {
  if (x.size() != size()) Fail("TpsDesign", "points", "expected one image point per point");
  const Eigen::MatrixX2d w = kernel_ * warp.kernel_weights() + affine_ * warp.affine().transpose();
  std::vector<double> r(x.size());
  for (size_t i = 0; i < x.size(); ++i) r[i] = (w.row(i).transpose() - x[i]).norm();
  return r;
}

TpsFit TpsDesign::Fit(const std::vector<Eigen::Vector2d>& x, const std::vector<int>& subset,
                      const TpsFitOptions& options) const {
  options.Check();
  if (x.size() != size()) Fail("FitTps", "points", "expected as many image as template points");
  std::vector<int> rows = subset;
  if (rows.empty())
    for (int i = 0; i < static_cast<int>(x.size()); ++i) rows.push_back(i);
  const int n = static_cast<int>(rows.size());
  const int nz = static_cast<int>(basis_.cols());
  if (n < 3) Fail("FitTps", "points", "expected at least 3 points");
  Eigen::MatrixXd kernel_design(n, nz), affine_design(n, 3);
  Eigen::MatrixX2d target(n, 2);
  for (int i = 0; i < n; ++i) {
    kernel_design.row(i) = kernel_basis_.row(rows[i]);
    affine_design.row(i) = affine_.row(rows[i]);
    target.row(i) = x[rows[i]].transpose();
  }
  // The affine part is unpenalised: project it out exactly (Wahba's construction), so an
  // affine map is reproduced to rounding whatever mu. With R = L L^T and the projected,
  // whitened design W = (I - P_A) X_z L^-T, the fit for mu solves (W^T W + n mu I) w = W^T t.
  // Cross-validation diagonalises W^T W = V diag(s2) V^T once: the smoother is then
  // H = P_A + F diag(1 / (s2 + n mu)) F^T with F = W V, and each candidate mu costs O(n l).
  // A fixed mu needs only a Cholesky factorisation.
  // P_A = Q_A Q_A^T with Q_A = A R_A^-1, R_A^T R_A = A^T A (3 x 3; A is well conditioned in
  // the normalised coordinates, and its Cholesky is far cheaper than a QR of n rows).
  const Eigen::LLT<Eigen::Matrix3d> gram(affine_design.transpose() * affine_design);
  const Eigen::Matrix3d ra = gram.matrixU();
  if (gram.info() != Eigen::Success ||
      std::abs(ra.diagonal().prod()) < 1e-12 * std::pow(ra.diagonal().cwiseAbs().maxCoeff(), 3))
    Fail("FitTps", "points", "the template points are collinear");
  const Eigen::MatrixXd qa =
      ra.transpose().triangularView<Eigen::Lower>().solve(affine_design.transpose()).transpose();
  Eigen::MatrixXd whitened = kernel_design - qa * (qa.transpose() * kernel_design);
  bending_llt_.matrixL().solveInPlace(whitened.transpose());  // now n x nz, whitened
  const Eigen::MatrixX2d affine_fit = qa * (qa.transpose() * target);
  const Eigen::MatrixX2d projected_target = target - affine_fit;
  const Eigen::VectorXd affine_leverage = qa.rowwise().squaredNorm();
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(nz, nz);
  normal.selfadjointView<Eigen::Lower>().rankUpdate(whitened.transpose());
  normal.triangularView<Eigen::StrictlyUpper>() = normal.transpose();
  const Eigen::MatrixX2d rhs = whitened.transpose() * projected_target;

  // The CV score of a fit: fitted values and the smoother's diagonal.
  const auto cv_of = [&](const Eigen::MatrixX2d& fitted, const Eigen::VectorXd& leverage) {
    double cv = 0;
    for (int i = 0; i < n; ++i) {
      const double one_minus = std::max(1.0 - leverage(i), 1e-6);
      cv += (target.row(i) - fitted.row(i)).squaredNorm() / (one_minus * one_minus);
    }
    return cv / n;
  };

  TpsFit fit;
  Eigen::MatrixX2d w;  // whitened kernel coefficients
  Eigen::LLT<Eigen::MatrixXd> regularised;
  if (options.mu >= 0) {
    fit.mu = options.mu;
    fit.method = SmoothingMethod::kFixed;
    regularised.compute(normal + n * fit.mu * Eigen::MatrixXd::Identity(nz, nz));
  }
  if (options.mu >= 0 && regularised.info() == Eigen::Success) {
    w = regularised.solve(rhs);
    Eigen::MatrixXd y = whitened.transpose();
    regularised.matrixL().solveInPlace(y);
    fit.cv_score =
        cv_of(affine_fit + whitened * w, affine_leverage + y.colwise().squaredNorm().transpose());
  } else {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normal);
    const Eigen::VectorXd s2 = eig.eigenvalues().cwiseMax(0.0);
    const Eigen::MatrixXd f = whitened * eig.eigenvectors();
    const Eigen::MatrixX2d c = eig.eigenvectors().transpose() * rhs;
    const Eigen::MatrixXd f2 = f.cwiseAbs2();
    const double s2_floor = 1e-13 * std::max(s2.maxCoeff(), 1e-300);
    const auto shrinkage = [&](double mu) {
      Eigen::VectorXd shrink(nz);
      for (int j = 0; j < nz; ++j) {
        const double d = s2(j) + n * mu;
        shrink(j) = d > s2_floor ? 1.0 / d : 0.0;
      }
      return shrink;
    };
    const auto score = [&](double mu) {
      const Eigen::VectorXd shrink = shrinkage(mu);
      return cv_of(affine_fit + f * (shrink.asDiagonal() * c), affine_leverage + f2 * shrink);
    };
    if (options.mu < 0) {
      fit.method = SmoothingMethod::kLeaveOneOutCv;
      // Whole decades first, then quarter decades around the best one.
      double best = std::numeric_limits<double>::infinity(), best_log = options.log10_mu_min;
      const auto try_log = [&](double log_mu) {
        log_mu = std::clamp(log_mu, options.log10_mu_min, options.log10_mu_max);
        const double cv = score(std::pow(10.0, log_mu));
        if (cv < best) {
          best = cv;
          best_log = log_mu;
        }
      };
      for (double e = options.log10_mu_min; e <= options.log10_mu_max + 1e-9; e += 1.0) try_log(e);
      const double centre = best_log;
      for (double d : {-0.75, -0.5, -0.25, 0.25, 0.5, 0.75}) try_log(centre + d);
      fit.mu = std::pow(10.0, best_log);
    }
    fit.cv_score = score(fit.mu);
    w = eig.eigenvectors() * (shrinkage(fit.mu).asDiagonal() * c);
  }
  // Either way the fitted values are the affine part plus the whitened kernel part.
  const Eigen::MatrixX2d fitted = affine_fit + whitened * w;
  fit.residuals.resize(n);
  for (int i = 0; i < n; ++i) fit.residuals[i] = (target.row(i) - fitted.row(i)).norm();
  const Eigen::MatrixX2d z = bending_llt_.matrixU().solve(w);
  const Eigen::MatrixX2d weights = basis_ * z;
  // Affine coefficients d from Q_A^T (t - X_z z) = R_A d.
  const Eigen::Matrix<double, 3, 2> affine_rhs = qa.transpose() * (target - kernel_design * z);
  const Eigen::Matrix<double, 3, 2> d = ra.triangularView<Eigen::Upper>().solve(affine_rhs);
  fit.warp = TpsWarp(centres_, origin_, scale_, weights, d.transpose());
  return fit;
}

TpsFit FitTps(const TpsGrid& grid, const std::vector<Eigen::Vector2d>& p,
              const std::vector<Eigen::Vector2d>& x, const TpsFitOptions& options) {
  if (p.size() != x.size()) Fail("FitTps", "points", "expected as many image as template points");
  if (p.size() < 3) Fail("FitTps", "points", "expected at least 3 points");
  return TpsDesign(grid, p).Fit(x, {}, options);
}

}  // namespace defrecon

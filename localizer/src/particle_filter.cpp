// Particle filter over map pixels (paper §III-C).
#include "localizer/particle_filter.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "localizer/rng.hpp"

namespace localizer {

bool ParticleFilterConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (num_particles < 1 || num_particles > 1000000)
    return fail("num_particles must be in [1, 1000000]");
  if (!(lambda_px >= 0.0) || !std::isfinite(lambda_px))
    return fail("lambda_px must be finite and >= 0");
  if (!(prior_sigma_scale > 0.0) || !std::isfinite(prior_sigma_scale))
    return fail("prior_sigma_scale must be > 0");
  return true;
}

ParticleFilter::ParticleFilter(const ParticleFilterConfig& config, std::uint64_t seed)
    : config_(config), seed_(seed) {
  std::string why;
  if (!config_.IsValid(&why))
    throw std::runtime_error("ParticleFilter: invalid ParticleFilterConfig: " + why);
}

void ParticleFilter::set_uniform_weights() {
  weights_.assign(particles_.size(),
                  particles_.empty() ? 0.0 : 1.0 / static_cast<double>(particles_.size()));
}

void ParticleFilter::init_uniform(const std::vector<cv::Point>& traversable_pixels) {
  if (traversable_pixels.empty())
    throw std::runtime_error("ParticleFilter::init_uniform: no traversable pixels");
  pixels_ = traversable_pixels;
  const std::uint64_t step = step_++;
  particles_.resize(static_cast<std::size_t>(config_.num_particles));
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    auto rng = ugvreg::Rng::keyed(hash_key(seed_, step, i));
    const cv::Point& p = pixels_[rng.below_scaled(pixels_.size())];
    particles_[i] = Eigen::Vector2d(p.x + rng.uniform(), p.y + rng.uniform());
  }
  set_uniform_weights();
  resample_pending_ = false;
}

void ParticleFilter::init_gaussian(const Gaussian2& prior) {
  const Eigen::Matrix2d cov =
      config_.prior_sigma_scale * config_.prior_sigma_scale * prior.covariance;
  const Eigen::LLT<Eigen::Matrix2d> llt(cov);
  if (!prior.mean.allFinite() || llt.info() != Eigen::Success)
    throw std::runtime_error("ParticleFilter::init_gaussian: covariance is not positive definite");
  const Eigen::Matrix2d L = llt.matrixL();
  const std::uint64_t step = step_++;
  particles_.resize(static_cast<std::size_t>(config_.num_particles));
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    auto rng = ugvreg::Rng::keyed(hash_key(seed_, step, i));
    const Eigen::Vector2d z(rng.normal(), rng.normal());
    particles_[i] = prior.mean + L * z;
  }
  set_uniform_weights();
  resample_pending_ = false;
}

void ParticleFilter::predict(const Eigen::Vector2d& prior_displacement_px) {
  if (!prior_displacement_px.allFinite())
    throw std::runtime_error("ParticleFilter::predict: non-finite displacement");
  resample_if_pending();
  const std::uint64_t step = step_++;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    auto rng = ugvreg::Rng::keyed(hash_key(seed_, step, i));
    particles_[i] +=
        prior_displacement_px + in_disc(rng, config_.lambda_px);  // Eq. (6), disc noise
  }
}

void ParticleFilter::update(const std::function<double(const Eigen::Vector2d&)>& likelihood_at,
                            const std::optional<Gaussian2>& prior) {
  resample_if_pending();
  ++step_;
  const double neg_inf = -std::numeric_limits<double>::infinity();
  std::vector<double> log_s(particles_.size()), log_n(particles_.size(), 0.0);
  bool any_likelihood = false;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    const double s = likelihood_at(particles_[i]);
    if (!(s >= 0.0) || !std::isfinite(s))
      throw std::runtime_error("ParticleFilter::update: likelihood must be finite and >= 0");
    log_s[i] = s > 0.0 ? std::log(s) : neg_inf;
    any_likelihood = any_likelihood || s > 0.0;
  }
  if (prior) {  // N(y; x~_t, sigma^2 Sigma) up to a constant, in log form
    const Eigen::Matrix2d cov =
        config_.prior_sigma_scale * config_.prior_sigma_scale * prior->covariance;
    const Eigen::LLT<Eigen::Matrix2d> llt(cov);
    if (!prior->mean.allFinite() || !cov.allFinite() || llt.info() != Eigen::Success)
      throw std::runtime_error(
          "ParticleFilter::update: prior covariance must be symmetric positive definite");
    for (std::size_t i = 0; i < particles_.size(); ++i)
      log_n[i] = -0.5 * llt.matrixL().solve(particles_[i] - prior->mean).squaredNorm();
  }
  if (!any_likelihood && !prior) {  // nothing to go on: start global localisation again
    if (!pixels_.empty())
      init_uniform(pixels_);
    else
      set_uniform_weights();
    return;
  }
  // Eq. (7): w ∝ S(y) N(y), normalised (log-sum-exp so a far prior cannot underflow all weights).
  double max_log = neg_inf;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    weights_[i] = any_likelihood ? log_s[i] + log_n[i] : log_n[i];
    max_log = std::max(max_log, weights_[i]);
  }
  double sum = 0.0;
  for (double& w : weights_) sum += (w = std::exp(w - max_log));
  for (double& w : weights_) w /= sum;
  resample_pending_ = true;
}

void ParticleFilter::resample_if_pending() {
  if (!resample_pending_) return;
  resample_pending_ = false;
  const std::uint64_t step = step_++;
  const std::size_t n = particles_.size();
  if (n == 0) return;
  auto rng = ugvreg::Rng::keyed(hash_key(seed_, step, ~std::uint64_t{0}));
  const double u0 = rng.uniform() / static_cast<double>(n);
  std::vector<Eigen::Vector2d> next(n);
  double cumulative = weights_[0];
  std::size_t src = 0;
  for (std::size_t i = 0; i < n; ++i) {  // systematic: one offset, n equally spaced pointers
    const double u = u0 + static_cast<double>(i) / static_cast<double>(n);
    while (u > cumulative && src + 1 < n) cumulative += weights_[++src];
    next[i] = particles_[src];
  }
  particles_ = std::move(next);
  set_uniform_weights();
}

Eigen::Vector2d ParticleFilter::estimate() const {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < particles_.size(); ++i)
    mean += weights_[i] * particles_[i];  // Eq. (8)
  return mean;
}

double ParticleFilter::spread_px() const {
  const Eigen::Vector2d mean = estimate();
  double sq = 0.0;
  for (std::size_t i = 0; i < particles_.size(); ++i)
    sq += weights_[i] * (particles_[i] - mean).squaredNorm();
  return std::sqrt(sq);
}

double ParticleFilter::effective_sample_size() const {
  double sq = 0.0;
  for (double w : weights_) sq += w * w;
  return sq > 0.0 ? 1.0 / sq : 0.0;
}

}  // namespace localizer

#pragma once
// The particle filter of paper §III-C, in continuous pixel coordinates of the map grid
// (x = column, y = row, pixel centres at +0.5).
//   motion:   y_t = y_{t-1} + (x~_t - x~_{t-1}) + u,  u uniform in a disc of radius lambda
//             (docs/METHOD.md decision: the paper's U[0, lambda] per coordinate would add +lambda/2
//             bias)
//   weight:   w ∝ S(y) * N(y; x~_t, sigma^2 Sigma)   (S's normaliser sum_p S(p) cancels)
//   estimate: x̄_t = sum_i w_i y_i
// Resampling is systematic (low variance) and deferred: update() leaves the normalised
// weights in place (so estimate() is exactly the weighted mean) and the next predict() or
// update() resamples first. Every random draw is a function of (seed, step, particle), so a
// seed reproduces a run exactly. Not thread-safe; one filter per thread.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace localizer {

struct Gaussian2 {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();            // px
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity();  // px^2, symmetric positive definite
};

struct ParticleFilterConfig {
  int num_particles = 2000;
  double lambda_px = 15.0;         // motion noise disc radius (15 px = 5.1 m at 0.34 m/px)
  double prior_sigma_scale = 1.0;  // sigma: the prior's covariance is sigma^2 * Sigma
  bool IsValid(std::string* why) const;
};

class ParticleFilter {
 public:
  // Throws std::runtime_error on an invalid config. Starts with no particles.
  ParticleFilter(const ParticleFilterConfig& config, std::uint64_t seed);

  // Global localisation: particles uniform over the given pixels (uniform inside each pixel),
  // equal weights. The pixels are kept to reinitialise (see update). Throws if empty.
  void init_uniform(const std::vector<cv::Point>& traversable_pixels);

  // Re-localisation: particles drawn from `prior` (its covariance scaled by sigma^2, as in
  // update), equal weights. Used when the prior and the particles disagree (pipeline.cpp).
  void init_gaussian(const Gaussian2& prior);

  // y += prior_displacement_px + u, u uniform in the disc of radius lambda_px.
  void predict(const Eigen::Vector2d& prior_displacement_px);

  // w_i ∝ likelihood_at(y_i) * N(y_i; prior) (prior optional: uniform), normalised.
  // likelihood_at must return finite values >= 0 (else std::runtime_error); it is called
  // once per particle, sequentially. If every likelihood is zero: with a prior the weights
  // become the prior alone; without one the filter reinitialises uniformly over the pixels
  // of init_uniform (or keeps its particles with equal weights if there were none).
  void update(const std::function<double(const Eigen::Vector2d&)>& likelihood_at,
              const std::optional<Gaussian2>& prior);

  Eigen::Vector2d estimate() const;      // sum_i w_i y_i; zero before initialisation
  double spread_px() const;              // weighted RMS distance of the particles to estimate()
  double effective_sample_size() const;  // 1 / sum_i w_i^2
  const std::vector<Eigen::Vector2d>& particles() const { return particles_; }
  const std::vector<double>& weights() const { return weights_; }  // normalised
  bool initialized() const { return !particles_.empty(); }

 private:
  void resample_if_pending();
  void set_uniform_weights();

  ParticleFilterConfig config_;
  std::uint64_t seed_;
  std::uint64_t step_ = 0;  // counts random operations: (seed, step, particle) keys every draw
  bool resample_pending_ = false;
  std::vector<cv::Point> pixels_;
  std::vector<Eigen::Vector2d> particles_;
  std::vector<double> weights_;
};

}  // namespace localizer

#pragma once
// Trajectory errors against the dataset's truth/ (true poses and simulated GPS): the one place
// besides the simulator that reads truth/. The localizer never does.

#include <filesystem>
#include <string>
#include <vector>

#include "localizer/dataset.hpp"

namespace ugvreg {

struct ErrorStats {
  std::size_t count = 0;
  double mean_m = 0, median_m = 0, p95_m = 0, max_m = 0;
};

struct TrajectoryErrors {
  std::vector<double> t_s;
  std::vector<double> error_truth_m, error_gps_m, heading_error_deg;
  std::vector<Eigen::Vector2d> error_vector_m;  // truth − estimate, map axes
  ErrorStats vs_truth, vs_gps;
  double mean_heading_error_deg = 0.0;
  double time_to_first_fix_s = -1.0;  // first time after which the error stays < 5 m; -1: never
};

// Matches estimates to truth by timestamp (within 1 ms); throws if an estimate has none.
TrajectoryErrors evaluate_trajectory(const std::vector<localizer::StampedPose>& estimate,
                                     const std::vector<localizer::StampedPose>& truth,
                                     const std::vector<localizer::StampedPose>& gps,
                                     const std::filesystem::path& estimate_file);

ErrorStats error_stats(std::vector<double> errors);

// The frame in the middle of the route's sharpest turn (routes turn at intersections): the
// largest change of the true heading between the frames `half` before and after it (lowest
// index on ties; 0 for a route too short).
std::size_t sharpest_turn(const std::vector<localizer::StampedPose>& truth, std::size_t half = 3);

}  // namespace ugvreg

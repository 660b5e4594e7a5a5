#pragma once
// A time-stamped SE(3) pose: one line of a TUM trajectory file (docs/DATASET.md), what the
// simulator writes (sim::write_tum) and the localizer reads and estimates. One type for one
// concept; the TUM writer and reader stay two independent implementations of the file format,
// checked against each other by the dataset round-trip tests.

#include <Eigen/Geometry>

namespace ugvreg {

struct StampedPose {
  double t_s = 0.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};

}  // namespace ugvreg

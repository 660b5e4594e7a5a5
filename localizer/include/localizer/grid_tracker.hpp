#pragma once
// The grid tracker: a Bayes (Markov) filter over a histogram of positions x map–SLAM rotations,
// the localizer's default tracker (docs/METHOD.md, "The grid tracker"; measured against the
// paper's tracker in docs/RESULTS.md).
//
// State: cells of cell_px x cell_px map pixels over the traversable ground, times num_headings
// hypotheses θ for the rotation that takes the SLAM frame into the map. Per frame:
//   motion:   each θ layer is shifted by R(θ)·Δ, Δ the SLAM displacement since the last frame,
//             blurred by the odometry noise (motion_sigma_m + motion_sigma_per_m·|Δ|), mixed
//             with its neighbouring θ layers (SLAM heading drift) and masked to the ground.
//   update:   p(q, θ) *= exp(β·(S(q) − max S)) · h(θ − θ_obs(q)), S(q) the best score of the
//             cell's pixels and θ_obs(q) the rotation its best heading shift implies
//             (shift heading − SLAM yaw); h a von Mises agreement with a floor.
//   mixing:   a share `uniform_mix` of the belief is spread uniformly (every place stays
//             reachable, so a kidnapped robot is found again).
// The estimate is the mode's cluster (cells within cluster_radius_m of the most probable
// cell): its weighted mean and covariance (plus the cells' own quantisation), the heading from
// the cluster's θ distribution. Status: `tracking` once the cluster holds tracking_mass of the
// belief and the frame's scores agree with it; `localizing` before the first fix; `lost`
// after one, when the belief spreads, the mode jumps, the frame's best score near the
// estimate falls lost_score_gap below the best anywhere, or SLAM makes an implausible step (a
// reset or a wrong loop closure: speed or yaw rate beyond the limits). Losing the fix widens
// the belief again (`widen_mix` of it spread uniformly; after a SLAM fault the rotation
// hypotheses too), and `tracking` returns only after confirm_frames good frames in a row
// holding reacquire_mass.
// Deterministic: no random numbers.

#include <string>

namespace localizer {

struct GridTrackerConfig {
  int cell_px = 3;        // cell side in map pixels (1.02 m at 0.34 m/px)
  int num_headings = 72;  // rotation hypotheses (5°)
  // β: likelihood exp(β max(S − max S, −score_cap)) per score unit. Decision (measured in
  // docs/RESULTS.md): RANGE's descriptor is the less discriminative one, and with β above
  // about 0.3 its belief follows a similar-looking parallel street for good.
  double score_beta_range = 0.25;
  double score_beta_semantic = 0.6;
  double score_cap = 8.0;  // robust likelihood: no frame penalises a place by more than exp(−β·cap)
  double heading_sigma_deg = 10.0;  // agreement of the observed heading with a hypothesis
  double heading_floor = 0.1;       // h's floor: the observed heading can be wrong (mirror streets)
  double motion_sigma_m = 0.3;      // odometry noise per frame
  double motion_sigma_per_m = 0.1;  // and per metre travelled
  double heading_drift_deg_per_sqrt_m = 0.3;  // SLAM heading random walk
  double uniform_mix = 1e-4;                  // share of the belief spread uniformly each frame
  double widen_mix = 0.5;                     // share spread uniformly when the fix is lost
  double max_speed_mps = 5.0;                 // SLAM steps faster than this are faults
  double max_yaw_rate_dps = 90.0;             // and turns faster than this
  double cluster_radius_m = 5.0;
  double tracking_mass = 0.85;        // cluster share needed to report `tracking`
  double max_tracking_sigma_m = 3.0;  // and at most this standard deviation (major axis)
  double lost_score_gap = 0.25;  // the estimate's best score below (1 − this)·max S: disagreement
  int confirm_frames = 3;        // good frames in a row that end a `lost` episode
  double reacquire_mass = 0.95;  // and the cluster share they need (a belief that has just
                                 // moved elsewhere must have settled)
  double jump_m = 8.0;           // the estimate moving this far from its prediction loses the fix
  // While tracking with at least window_mass of the belief in the mode's cluster, only the
  // cells within window_m of the estimate are kept; the rest of the map is the uniform floor
  // (uniform_mix keeps every place reachable; a disagreeing frame widens to the whole map).
  double window_m = 30.0;
  double window_mass = 0.99;
  bool IsValid(std::string* why) const;
};

}  // namespace localizer

#pragma once
// The semantic classes of the simulator's ground truth (docs/DATASET.md, "Class table").
// The numeric values are part of the dataset format: label images and training exports store
// them as they are. truth/labels/*.label store each class's SemanticKITTI id instead (the one
// place that mapping lives is kClasses in semantic_class.cpp; truth/labels.yaml carries it, in
// semantic-kitti.yaml's shape, to every reader).

#include <cstdint>
#include <optional>
#include <string_view>

namespace sim {

enum class SemanticClass : std::uint8_t {
  kUnlabeled = 0,  // sky, nothing hit
  kRoad = 1,
  kSidewalk = 2,  // paved ground that is not road
  kGrass = 3,
  kBuilding = 4,
  kTreeCanopy = 5,
  kTreeTrunk = 6,
  kShrub = 7,
  kVehicle = 8,   // movable: cars, vans
  kObstacle = 9,  // movable: containers, barriers, new obstacles
};
inline constexpr int kNumSemanticClasses = 10;

struct ClassInfo {
  SemanticClass id;
  std::string_view name;   // also the MTL material name prefix that selects the class
  std::uint8_t r, g, b;    // colour of the class in label visualisations
  float reflectance;       // diffuse LiDAR reflectance in [0, 1] (905 nm)
  std::uint16_t kitti_id;  // SemanticKITTI class id in .label files (several classes may share one)
  std::string_view kitti_name;  // and its semantic-kitti.yaml name
};

// One row per class, indexed by the enum value.
const ClassInfo& class_info(SemanticClass c);

// SemanticKITTI's colour of a class id it uses (semantic-kitti.yaml color_map, B G R).
struct KittiColour {
  std::uint16_t id;
  std::uint8_t b, g, r;
};
const KittiColour* kitti_colour(std::uint16_t kitti_id);  // nullptr if not one of ours

// The class whose name is a prefix of `material_name` ("building_wall_3" -> kBuilding),
// or nullopt when none is.
std::optional<SemanticClass> class_from_material_name(std::string_view material_name);

}  // namespace sim

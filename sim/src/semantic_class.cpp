#include "sim/semantic_class.hpp"

#include <array>

namespace sim {
namespace {

constexpr std::array<ClassInfo, kNumSemanticClasses> kClasses{{
    {SemanticClass::kUnlabeled, "unlabeled", 0, 0, 0, 0.0f, 0, "unlabeled"},
    {SemanticClass::kRoad, "road", 128, 64, 128, 0.12f, 40, "road"},
    {SemanticClass::kSidewalk, "sidewalk", 244, 35, 232, 0.25f, 48, "sidewalk"},
    {SemanticClass::kGrass, "grass", 152, 251, 152, 0.45f, 72, "terrain"},
    {SemanticClass::kBuilding, "building", 70, 70, 70, 0.35f, 50, "building"},
    {SemanticClass::kTreeCanopy, "tree_canopy", 107, 142, 35, 0.50f, 70, "vegetation"},
    {SemanticClass::kTreeTrunk, "tree_trunk", 120, 80, 40, 0.30f, 71, "trunk"},
    {SemanticClass::kShrub, "shrub", 60, 180, 60, 0.45f, 70,
     "vegetation"},  // SemanticKITTI has no shrub
    {SemanticClass::kVehicle, "vehicle", 0, 0, 142, 0.60f, 10, "car"},
    {SemanticClass::kObstacle, "obstacle", 220, 160, 0, 0.55f, 99, "other-object"},
}};

constexpr KittiColour kKittiColours[] = {{0, 0, 0, 0},     {10, 245, 150, 100}, {40, 255, 0, 255},
                                         {48, 75, 0, 75},  {50, 0, 200, 255},   {70, 0, 175, 0},
                                         {71, 0, 60, 135}, {72, 80, 240, 150},  {99, 255, 255, 50}};

}  // namespace

const ClassInfo& class_info(SemanticClass c) { return kClasses[static_cast<std::size_t>(c)]; }

const KittiColour* kitti_colour(std::uint16_t kitti_id) {
  for (const KittiColour& c : kKittiColours)
    if (c.id == kitti_id) return &c;
  return nullptr;
}

std::optional<SemanticClass> class_from_material_name(std::string_view material_name) {
  // Longest match first is unnecessary: no class name is a prefix of another.
  for (const ClassInfo& info : kClasses) {
    if (info.id != SemanticClass::kUnlabeled &&
        material_name.substr(0, info.name.size()) == info.name) {
      return info.id;
    }
  }
  return std::nullopt;
}

}  // namespace sim

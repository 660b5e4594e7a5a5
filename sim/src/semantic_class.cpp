#include "sim/semantic_class.hpp"

#include <array>

namespace sim {
namespace {

constexpr std::array<ClassInfo, kNumSemanticClasses> kClasses{{
    {SemanticClass::kUnlabeled, "unlabeled", 0, 0, 0, 0.0f},
    {SemanticClass::kRoad, "road", 128, 64, 128, 0.12f},
    {SemanticClass::kSidewalk, "sidewalk", 244, 35, 232, 0.25f},
    {SemanticClass::kGrass, "grass", 152, 251, 152, 0.45f},
    {SemanticClass::kBuilding, "building", 70, 70, 70, 0.35f},
    {SemanticClass::kTreeCanopy, "tree_canopy", 107, 142, 35, 0.50f},
    {SemanticClass::kTreeTrunk, "tree_trunk", 120, 80, 40, 0.30f},
    {SemanticClass::kShrub, "shrub", 60, 180, 60, 0.45f},
    {SemanticClass::kVehicle, "vehicle", 0, 0, 142, 0.60f},
    {SemanticClass::kObstacle, "obstacle", 220, 160, 0, 0.55f},
}};

}  // namespace

const ClassInfo& class_info(SemanticClass c) { return kClasses[static_cast<std::size_t>(c)]; }

std::optional<SemanticClass> class_from_material_name(std::string_view material_name) {
  // Longest match first is unnecessary: no class name is a prefix of another.
  for (const ClassInfo& info : kClasses) {
    if (info.id != SemanticClass::kUnlabeled && material_name.substr(0, info.name.size()) == info.name) {
      return info.id;
    }
  }
  return std::nullopt;
}

}  // namespace sim

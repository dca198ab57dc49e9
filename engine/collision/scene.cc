#include "engine/collision/scene.h"

#include <set>

#include <fmt/format.h>

namespace trajopt::collision {

Status ValidateScene(const Scene& scene) {
  std::set<std::string, std::less<>> ids;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& object = scene.objects[i];
    if (object.id.empty()) {
      return InvalidArgument("INVALID_OBJECT_ID", fmt::format("scene object #{}: id is empty", i));
    }
    if (object.id.size() > kMaxIdBytes) {
      return InvalidArgument("ID_TOO_LONG",
                             fmt::format("scene object #{}: id has {} bytes; at most {}", i,
                                         object.id.size(), kMaxIdBytes));
    }
    if (!ids.insert(object.id).second) {
      return InvalidArgument("DUPLICATE_OBJECT_ID",
                             fmt::format("scene object '{}': id is used twice", object.id));
    }
    const std::string what = fmt::format("scene object '{}'", object.id);
    TRAJOPT_RETURN_IF_ERROR(ValidateShape(object.shape, what));
    TRAJOPT_RETURN_IF_ERROR(ValidatePose(object.X_WO, what));
  }
  return absl::OkStatus();
}

}  // namespace trajopt::collision

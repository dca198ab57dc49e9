#include "engine/io/openrave_env.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <optional>
#include <utility>

#include <fmt/format.h>
#include <tinyxml2.h>

#include "engine/io/text_file.h"

namespace trajopt::io {
namespace {

using tinyxml2::XMLElement;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Reads one document; every error names the source, line and element.
class EnvReader {
 public:
  explicit EnvReader(std::string_view source) : source_(source) {}

  StatusOr<OpenRaveEnv> Read(const XMLElement& root) {
    const std::string tag = Lower(root.Name());
    if (tag == "kinbody") {
      TRAJOPT_RETURN_IF_ERROR(ReadKinBody(root));
    } else if (tag == "environment") {
      for (const XMLElement* e = root.FirstChildElement(); e != nullptr;
           e = e->NextSiblingElement()) {
        const std::string child = Lower(e->Name());
        if (child == "kinbody") {
          TRAJOPT_RETURN_IF_ERROR(ReadKinBody(*e));
        } else if (child == "robot") {
          TRAJOPT_RETURN_IF_ERROR(ReadRobot(*e));
        } else if (child != "bkgndcolor" && child != "camtrans" && child != "camrotationaxis" &&
                   child != "camrotmat" && child != "camfocal") {
          return Unsupported(*e, "is not supported");
        }
      }
    } else if (tag == "robot") {
      return Unsupported(root, "is a robot file, not an environment (load the robot's URDF)");
    } else {
      return Invalid(root, "the root element must be <Environment> or <KinBody>");
    }
    Status valid = collision::ValidateScene(env_.scene);
    if (!valid.ok()) {
      return InvalidArgument(kOpenRaveEnvInvalid,
                             fmt::format("{}: {}", source_, std::string(valid.message())));
    }
    return std::move(env_);
  }

 private:
  Status Error(const char* reason, const XMLElement& e, std::string_view what) const {
    return InvalidArgument(
        reason, fmt::format("{}: line {}: <{}>: {}", source_, e.GetLineNum(), e.Name(), what));
  }
  Status Invalid(const XMLElement& e, std::string_view what) const {
    return Error(kOpenRaveEnvInvalid, e, what);
  }
  Status Unsupported(const XMLElement& e, std::string_view what) const {
    return Error(kOpenRaveEnvUnsupported, e, what);
  }

  // The value of attribute `name` (any case), or "".
  static std::string Attribute(const XMLElement& e, std::string_view name) {
    for (const tinyxml2::XMLAttribute* a = e.FirstAttribute(); a != nullptr; a = a->Next()) {
      if (Lower(a->Name()) == name) return a->Value();
    }
    return "";
  }

  // The element's text as finite numbers; `count` of them unless 0.
  StatusOr<std::vector<double>> Numbers(const XMLElement& e, size_t count) const {
    std::vector<double> values;
    const char* text = e.GetText();
    const std::string_view s = text == nullptr ? "" : text;
    size_t i = 0;
    while (i < s.size()) {
      if (std::isspace(static_cast<unsigned char>(s[i]))) {
        ++i;
        continue;
      }
      size_t j = i;
      while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
      const std::string_view word = s.substr(i, j - i);
      // from_chars takes no leading '+'; OpenRAVE's streams do.
      const std::string_view digits = word.front() == '+' ? word.substr(1) : word;
      double v = 0;
      const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
      if (ec != std::errc() || end != digits.data() + digits.size() || !std::isfinite(v)) {
        return Invalid(e, fmt::format("'{}' is not a finite number", word));
      }
      values.push_back(v);
      i = j;
    }
    if (count != 0 && values.size() != count) {
      return Invalid(e, fmt::format("expected {} numbers, got {}", count, values.size()));
    }
    return values;
  }

  // Applies a pose element (translation, rotationaxis, quat, rotationmat) to
  // X as OpenRAVE does; false when `tag` is not one.
  StatusOr<bool> ApplyPose(const XMLElement& e, const std::string& tag,
                           Eigen::Isometry3d* X) const {
    Eigen::Matrix3d R;
    if (tag == "translation") {
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> v, Numbers(e, 3));
      X->translation() += Eigen::Vector3d(v[0], v[1], v[2]);
      return true;
    } else if (tag == "rotationaxis") {
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> v, Numbers(e, 4));
      const Eigen::Vector3d axis(v[0], v[1], v[2]);
      if (axis.norm() < 1e-12) return Invalid(e, "the rotation axis is zero");
      R = Eigen::AngleAxisd(v[3] * M_PI / 180.0, axis.normalized()).toRotationMatrix();
    } else if (tag == "quat") {
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> v, Numbers(e, 4));
      const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);  // w x y z
      if (q.norm() < 1e-12) return Invalid(e, "the quaternion is zero");
      R = q.normalized().toRotationMatrix();
    } else if (tag == "rotationmat") {
      TRAJOPT_ASSIGN_OR_RETURN(std::vector<double> v, Numbers(e, 9));
      R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v.data());
      if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || R.determinant() < 0) {
        return Invalid(e, "is not a rotation matrix");
      }
    } else {
      return false;
    }
    X->linear() = R * X->linear();
    return true;
  }

  Status ReadRobot(const XMLElement& e) {
    OpenRaveRobot robot;
    robot.name = Attribute(e, "name");
    robot.file = Attribute(e, "file");
    robot.line = e.GetLineNum();
    for (const XMLElement* c = e.FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      const std::string tag = Lower(c->Name());
      if (tag == "jointvalues") {
        TRAJOPT_ASSIGN_OR_RETURN(robot.joint_values, Numbers(*c, 0));
      } else {
        // The rest of the robot is skipped with it.
        TRAJOPT_RETURN_IF_ERROR(ApplyPose(*c, tag, &robot.X_WR).status());
      }
    }
    env_.notes.push_back(fmt::format("line {}: <{}> '{}'{} skipped: register the robot itself",
                                     robot.line, e.Name(), robot.name,
                                     robot.file.empty() ? "" : fmt::format(" ({})", robot.file)));
    env_.robots.push_back(std::move(robot));
    return Status();
  }

  Status ReadKinBody(const XMLElement& e) {
    const std::string name = Attribute(e, "name");
    if (name.empty()) return Invalid(e, "needs a name");
    if (!Attribute(e, "file").empty()) {
      return Unsupported(e, fmt::format("'{}': file '{}': kinbody files are not read", name,
                                        Attribute(e, "file")));
    }
    Eigen::Isometry3d X_WK = Eigen::Isometry3d::Identity();
    // Bodies in the kinbody frame, by name, for <offsetfrom>.
    std::vector<std::pair<std::string, Eigen::Isometry3d>> bodies;
    std::vector<collision::SceneObject> objects;  // posed in the kinbody frame
    int joints = 0;
    for (const XMLElement* c = e.FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      const std::string tag = Lower(c->Name());
      TRAJOPT_ASSIGN_OR_RETURN(bool pose, ApplyPose(*c, tag, &X_WK));
      if (pose) continue;
      if (tag == "body") {
        TRAJOPT_RETURN_IF_ERROR(ReadBody(*c, name, &bodies, &objects));
      } else if (tag == "joint") {
        ++joints;
      } else if (tag != "transparency" && tag != "adjacent") {
        return Unsupported(*c, fmt::format("in kinbody '{}' is not supported", name));
      }
    }
    if (joints > 0) {
      env_.notes.push_back(fmt::format("line {}: kinbody '{}': {} joint(s) held at the file's pose",
                                       e.GetLineNum(), name, joints));
    }
    for (collision::SceneObject& object : objects) {
      object.X_WO = X_WK * object.X_WO;
      env_.scene.objects.push_back(std::move(object));
    }
    return Status();
  }

  Status ReadBody(const XMLElement& e, const std::string& kinbody,
                  std::vector<std::pair<std::string, Eigen::Isometry3d>>* bodies,
                  std::vector<collision::SceneObject>* objects) {
    const std::string name = Attribute(e, "name");
    const std::string label = name.empty() ? std::to_string(bodies->size()) : name;
    Eigen::Isometry3d X_KB = Eigen::Isometry3d::Identity();
    std::optional<Eigen::Isometry3d> X_KF;      // the <offsetfrom> body
    std::vector<collision::SceneObject> geoms;  // posed in the body frame
    for (const XMLElement* c = e.FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      const std::string tag = Lower(c->Name());
      TRAJOPT_ASSIGN_OR_RETURN(bool pose, ApplyPose(*c, tag, &X_KB));
      if (pose) continue;
      if (tag == "geom") {
        TRAJOPT_ASSIGN_OR_RETURN(collision::SceneObject geom, ReadGeom(*c));
        geoms.push_back(std::move(geom));
      } else if (tag == "offsetfrom") {
        const std::string_view trimmed = Trim(c->GetText() == nullptr ? "" : c->GetText());
        if (trimmed.empty()) return Invalid(*c, "names no body");
        auto it = std::find_if(bodies->begin(), bodies->end(),
                               [&](const auto& b) { return b.first == trimmed; });
        if (it == bodies->end()) {
          return Invalid(*c, fmt::format("no earlier body '{}' in kinbody '{}'", trimmed, kinbody));
        }
        X_KF = it->second;
      } else if (tag != "mass") {
        return Unsupported(*c, fmt::format("in body '{}/{}' is not supported", kinbody, label));
      }
    }
    if (X_KF) X_KB = *X_KF * X_KB;
    bodies->emplace_back(name, X_KB);
    for (size_t k = 0; k < geoms.size(); ++k) {
      geoms[k].id = geoms.size() == 1 ? fmt::format("{}/{}", kinbody, label)
                                      : fmt::format("{}/{}/{}", kinbody, label, k);
      geoms[k].X_WO = X_KB * geoms[k].X_WO;
      if (env_.scene.objects.size() + objects->size() >= kMaxOpenRaveEnvGeoms) {
        return Invalid(e, fmt::format("more than {} geoms", kMaxOpenRaveEnvGeoms));
      }
      objects->push_back(std::move(geoms[k]));
    }
    return Status();
  }

  StatusOr<collision::SceneObject> ReadGeom(const XMLElement& e) const {
    const std::string type = Lower(Attribute(e, "type"));
    if (type != "box" && type != "sphere" && type != "cylinder") {
      if (type.empty()) return Invalid(e, "needs a type");
      return Unsupported(e, fmt::format("type '{}' is not supported", Attribute(e, "type")));
    }
    collision::SceneObject object;
    std::optional<std::vector<double>> extents, radius, height;
    for (const XMLElement* c = e.FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      const std::string tag = Lower(c->Name());
      TRAJOPT_ASSIGN_OR_RETURN(bool pose, ApplyPose(*c, tag, &object.X_WO));
      if (pose) continue;
      std::optional<std::vector<double>>* size = tag == "extents" && type == "box"       ? &extents
                                                 : tag == "radius" && type != "box"      ? &radius
                                                 : tag == "height" && type == "cylinder" ? &height
                                                                                         : nullptr;
      if (size != nullptr) {
        if (*size) return Invalid(*c, "given twice");
        TRAJOPT_ASSIGN_OR_RETURN(*size, Numbers(*c, tag == "extents" ? 3 : 1));
      } else if (tag == "data" || tag == "collision") {
        return Unsupported(*c, "mesh files are not read");
      } else if (tag != "diffusecolor" && tag != "ambientcolor" && tag != "transparency" &&
                 tag != "render") {
        return Unsupported(*c, fmt::format("in a {} geom is not supported", type));
      }
    }
    if (type == "box") {
      if (!extents) return Invalid(e, "a box needs <extents>");
      object.shape = Box{2 * Eigen::Vector3d((*extents)[0], (*extents)[1], (*extents)[2])};
    } else if (type == "sphere") {
      if (!radius) return Invalid(e, "a sphere needs <radius>");
      object.shape = Sphere{(*radius)[0]};
    } else {
      if (!radius || !height) return Invalid(e, "a cylinder needs <radius> and <height>");
      object.shape = Cylinder{(*radius)[0], (*height)[0]};
      // OpenRAVE's cylinders run along y; ours along z: turn z onto y.
      object.X_WO.linear() =
          object.X_WO.linear() * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX());
    }
    return object;
  }

  std::string_view source_;
  OpenRaveEnv env_;
};

}  // namespace

StatusOr<OpenRaveEnv> ParseOpenRaveEnv(std::string_view xml, std::string_view source) {
  if (xml.size() > kMaxOpenRaveEnvBytes) {
    return InvalidArgument(kOpenRaveEnvInvalid,
                           fmt::format("{}: {} bytes, more than the {} an environment may have",
                                       source, xml.size(), kMaxOpenRaveEnvBytes));
  }
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
    return InvalidArgument(
        kOpenRaveEnvInvalid,
        fmt::format("{}: line {}: malformed XML: {}", source, doc.ErrorLineNum(), doc.ErrorStr()));
  }
  const XMLElement* root = doc.RootElement();
  if (root == nullptr) {
    return InvalidArgument(kOpenRaveEnvInvalid, fmt::format("{}: no root element", source));
  }
  return EnvReader(source).Read(*root);
}

StatusOr<OpenRaveEnv> LoadOpenRaveEnv(const std::string& path) {
  TRAJOPT_ASSIGN_OR_RETURN(std::string xml, ReadTextFile(path));
  return ParseOpenRaveEnv(xml, FileName(path));
}

}  // namespace trajopt::io

#pragma once
// OpenRAVE environment XML, the scenes the original TrajOpt problems were
// planned in (../shared/trajopt_json/*.env.xml):
//
//   <Environment>
//     <Robot name="pr2" file="robots/pr2-beta-static.zae">
//       <jointvalues>0 0 ... 0.31 ...</jointvalues>
//     </Robot>
//     <KinBody name="table">
//       <Translation>1.1 0 0</Translation>
//       <Body type="static" name="table_link">
//         <Geom type="box"><Translation>0 0 .8</Translation><extents>.85 .55 .06</extents></Geom>
//       </Body>
//     </KinBody>
//   </Environment>
//
// Each <Geom> becomes one SceneObject posed as OpenRAVE poses it:
// X_WO = X_WK (KinBody) * X_KB (Body, times its <offsetfrom> body's pose) *
// X_BG (Geom). In each of these, <translation> adds to the position and
// <rotationaxis> (axis, angle in degrees), <quat> (w x y z) and
// <rotationmat> (row-major) rotate about the frame's own origin, later ones
// applied after earlier ones; position and rotation do not mix. Shapes:
// box <extents> (HALF sizes: SceneObject sizes are full), sphere <radius>,
// cylinder <radius> <height> along the geom frame's y axis (OpenRAVE's
// convention; ours is z, so X_WO gets a +90 degree turn about x). Element and
// attribute names are case-insensitive, as OpenRAVE reads them.
//
// Ids: "<kinbody>/<body>" (an unnamed body: its index in the kinbody), with
// "/<k>" (the geom's index in the body) when the body has several geoms.
// A root <KinBody> (a kinbody file) reads as an environment holding it.
//
// Read past: appearance (colours, transparency, <render> files, which are
// visual only), <Mass>, camera settings, and <Joint>s (an articulated body
// is a fixed obstacle at the pose its file gives, the joints' zero; the
// result notes it). <Robot>s are skipped with a note and returned, so the
// caller can register the robot itself (its URDF) and set its joint values.
//
// Anything else is an error naming the file, line and element, never
// geometry dropped: OPENRAVE_ENV_UNSUPPORTED for valid OpenRAVE this reader
// does not turn into primitives (trimesh geoms, <data>/<collision> mesh
// files, <KinBody file=...>, kinbodies nested in kinbodies, unknown
// elements, a robot file as the root), OPENRAVE_ENV_INVALID for malformed
// input (bad XML, missing or repeated sizes, bad numbers, zero rotation
// axes, an unknown <offsetfrom>, inputs over the limits below, an invalid
// scene as collision::ValidateScene judges it). Messages read
//   "pr2_table.env.xml: line 6: <Geom>: type 'trimesh' is not supported".

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "engine/collision/scene.h"
#include "engine/common/status.h"

namespace trajopt::io {

inline constexpr char kOpenRaveEnvInvalid[] = "OPENRAVE_ENV_INVALID";
inline constexpr char kOpenRaveEnvUnsupported[] = "OPENRAVE_ENV_UNSUPPORTED";

// Input limits: the document's size and the number of geoms it yields.
inline constexpr size_t kMaxOpenRaveEnvBytes = size_t{8} << 20;
inline constexpr size_t kMaxOpenRaveEnvGeoms = 10'000;

// A <Robot> the reader skipped.
struct OpenRaveRobot {
  std::string name;
  std::string file;  // the robot file it names (not read), "" when inline
  Eigen::Isometry3d X_WR = Eigen::Isometry3d::Identity();  // its <translation>/<rotation*>
  // <jointvalues>, in the order of the robot file's DOFs (for
  // pr2-beta-static: 12 caster DOFs, then torso_lift_joint, head, left arm
  // and gripper, right arm and gripper); empty when not given.
  std::vector<double> joint_values;
  int line = 0;
};

struct OpenRaveEnv {
  collision::Scene scene;
  std::vector<OpenRaveRobot> robots;
  // What was read past that a reader should know of: skipped robots, joints
  // held at the file's pose ("line 2: <Robot> 'pr2' skipped: ...").
  std::vector<std::string> notes;
};

// `source` names the document in errors (usually the file name).
StatusOr<OpenRaveEnv> ParseOpenRaveEnv(std::string_view xml, std::string_view source);
// Reads the file (FILE_NOT_FOUND when it cannot be read) and parses it.
StatusOr<OpenRaveEnv> LoadOpenRaveEnv(const std::string& path);

}  // namespace trajopt::io

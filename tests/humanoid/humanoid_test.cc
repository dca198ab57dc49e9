// The humanoid planner (engine/planning/humanoid_planner.h) on the Atlas of
// ../shared/robots/atlas_v3: the whole-body centre of mass and its Jacobian
// against a computation of their own, the stability term's linearization,
// the checks the issue asks of every plan (COM inside the support polygon at
// every state and between them, planted feet within 1 mm and 0.01 rad,
// collision-free by the validator) and the errors of bad requests.

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <tinyxml2.h>

#include "bench/atlas_walks.h"
#include "engine/collision/robot_geometry.h"
#include "engine/collision/validator.h"
#include "engine/common/se3.h"
#include "engine/kinematics/center_of_mass.h"
#include "engine/planning/humanoid_terms.h"
#include "tests/support/shared_data.h"

namespace trajopt::planning {
namespace {

using bench::AtlasWalk;

constexpr const char* kAtlasUrdf = "robots/atlas_v3/Atlas/urdf/atlas_convex_hull.relobj.urdf";

std::string SrdfPath() { return trajopt::testing::SourceDir() + "/models/atlas/atlas.srdf"; }

// Link name -> (mass, COM in the link frame), read straight from the XML.
std::map<std::string, std::pair<double, Eigen::Vector3d>> UrdfInertials(const std::string& urdf) {
  tinyxml2::XMLDocument doc;
  EXPECT_EQ(doc.LoadFile(urdf.c_str()), tinyxml2::XML_SUCCESS);
  std::map<std::string, std::pair<double, Eigen::Vector3d>> out;
  for (auto* link = doc.RootElement()->FirstChildElement("link"); link != nullptr;
       link = link->NextSiblingElement("link")) {
    const auto* inertial = link->FirstChildElement("inertial");
    if (inertial == nullptr) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    if (const auto* origin = inertial->FirstChildElement("origin")) {
      std::sscanf(origin->Attribute("xyz"), "%lf %lf %lf", &c.x(), &c.y(), &c.z());
    }
    out[link->Attribute("name")] = {inertial->FirstChildElement("mass")->DoubleAttribute("value"),
                                    c};
  }
  return out;
}

// The centre of mass from the XML inertials and the link poses.
Eigen::Vector3d IndependentCom(const kinematics::RobotModel& model,
                               const std::map<std::string, std::pair<double, Eigen::Vector3d>>& in,
                               const Eigen::VectorXd& q) {
  kinematics::KinematicsState state(model);
  kinematics::ForwardKinematics(model, q, &state);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double mass = 0;
  for (const auto& [name, inertial] : in) {
    sum += inertial.first * (state.X_WL(*model.FindLink(name)) * inertial.second);
    mass += inertial.first;
  }
  return sum / mass;
}

// The Atlas is loaded once for the suite (3 s under ASan).
class Atlas : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    TRAJOPT_REQUIRE_SHARED(urdf, kAtlasUrdf);
    urdf_ = urdf;
    auto model = bench::LoadAtlas(urdf, SrdfPath());
    ASSERT_TRUE(model.ok()) << model.status();
    model_ = *model;
    auto robot = collision::RobotGeometry::Build(model_);
    ASSERT_TRUE(robot.ok()) << robot.status();
    robot_ = *robot;
  }
  static void TearDownTestSuite() {
    robot_.reset();
    model_.reset();
  }
  void SetUp() override {
    if (robot_ == nullptr) GTEST_SKIP() << "the Atlas did not load (see the suite's message)";
  }

  Eigen::VectorXd Full(const Eigen::VectorXd& group_q) const {
    Eigen::VectorXd q = model_->default_configuration();
    const kinematics::Group& g = *model_->FindGroup("whole_body");
    for (size_t k = 0; k < g.dofs.size(); ++k) q(g.dofs[k]) = group_q(k);
    return q;
  }

  static inline std::string urdf_;
  static inline std::shared_ptr<const kinematics::RobotModel> model_;
  static inline std::shared_ptr<const collision::RobotGeometry> robot_;
};

TEST_F(Atlas, CenterOfMassMatchesASumOverTheUrdfInertials) {
  const auto inertials = UrdfInertials(urdf_);
  ASSERT_EQ(inertials.size(), 29u);
  double mass = 0;
  for (const auto& [name, inertial] : inertials) mass += inertial.first;
  EXPECT_NEAR(kinematics::TotalMass(*model_), mass, 1e-9);
  EXPECT_EQ(model_->links()[*model_->FindLink("l_foot")].contact_points_L.size(), 4u);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  kinematics::KinematicsState state(*model_);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd q(model_->num_dofs());
    for (int d = 0; d < q.size(); ++d) {
      const double lo = std::max(model_->lower_limits()(d), -1.0);
      const double hi = std::min(model_->upper_limits()(d), 1.0);
      q(d) = lo + (hi - lo) * (u(rng) + 1) / 2;
    }
    kinematics::ForwardKinematics(*model_, q, &state);
    EXPECT_LT(
        (kinematics::CenterOfMass(*model_, state) - IndependentCom(*model_, inertials, q)).norm(),
        1e-12);
  }
}

TEST_F(Atlas, CenterOfMassJacobianMatchesFiniteDifferences) {
  const auto inertials = UrdfInertials(urdf_);
  const Eigen::VectorXd q = Full(bench::Fig8Walk(*model_).request.plan.start);
  kinematics::KinematicsState state(*model_);
  kinematics::ForwardKinematics(*model_, q, &state);
  const int n = model_->num_dofs();
  Eigen::MatrixXd J(3, n), scratch(3, n);
  kinematics::CenterOfMassJacobian(*model_, state, J, scratch);
  constexpr double h = 1e-6;
  for (int d = 0; d < n; ++d) {
    Eigen::VectorXd plus = q, minus = q;
    plus(d) += h;
    minus(d) -= h;
    const Eigen::Vector3d fd =
        (IndependentCom(*model_, inertials, plus) - IndependentCom(*model_, inertials, minus)) /
        (2 * h);
    EXPECT_LT((J.col(d) - fd).norm(), 1e-7) << model_->dof_name(d);
  }
}

TEST_F(Atlas, StabilityTermIsLinearizedWithTheComJacobian) {
  const AtlasWalk walk = bench::Fig8Walk(*model_);
  const int T = 3;
  const kinematics::Group& g = *model_->FindGroup("whole_body");
  const TrajectoryLayout layout(T, g.dofs, model_->default_configuration());
  kinematics::KinematicsState state(*model_);
  kinematics::ForwardKinematics(*model_, Full(walk.request.plan.start), &state);
  auto polygon = MakeSupportPolygon(SupportPoints(*model_, state, {*model_->FindLink("l_foot")}));
  ASSERT_TRUE(polygon.ok()) << polygon.status();
  EXPECT_EQ(polygon->normals.size(), 4u);  // the sole's four corners
  auto term = MakeStabilityConstraint(*model_, layout, *polygon, 0.02, 1, T - 1);
  Eigen::VectorXd x =
      layout.FromMatrix(walk.request.plan.start.transpose().replicate(T, 1) +
                        0.05 * Eigen::MatrixXd::Random(T, static_cast<int>(g.dofs.size())));
  std::vector<sco::ConstraintValue> values, plus, minus;
  std::vector<sco::ConstraintPiece> pieces;
  term->Value(x, &values);
  term->Convexify(x, &pieces);
  ASSERT_EQ(values.size(), 2u * 4u);
  ASSERT_EQ(pieces.size(), values.size());
  constexpr double h = 1e-6;
  for (int i = 0; i < x.size(); ++i) {
    Eigen::VectorXd xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    plus.clear();
    minus.clear();
    term->Value(xp, &plus);
    term->Value(xm, &minus);
    for (size_t j = 0; j < values.size(); ++j) {
      double coefficient = 0;
      for (size_t k = 0; k < pieces[j].expr.indices.size(); ++k) {
        if (pieces[j].expr.indices[k] == i) coefficient += pieces[j].expr.coefficients[k];
      }
      EXPECT_NEAR(pieces[j].expr.constant, values[j].value, 1e-12);
      EXPECT_NEAR(coefficient, (plus[j].value - minus[j].value) / (2 * h), 1e-6)
          << "variable " << i << " half-plane " << j;
    }
  }
}

// Two links of 1 kg and 3 kg on a prismatic joint, the second with two
// contact points: the loader's inertials and contact points, and the COM.
std::string TwoMassUrdf(const std::string& mass) {
  const std::string inertia = R"(<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>)";
  return R"(<robot name="two"><link name="a"><inertial><mass value="1"/>
    <origin xyz="0 0 1"/>)" +
         inertia + R"(</inertial></link>
    <link name="b"><inertial><mass value=")" +
         mass + R"("/><origin xyz="1 0 0"/>)" + inertia + R"(</inertial>
    <collision><origin xyz="0.1 0.2 -0.3"/><geometry><sphere radius="0"/></geometry></collision>
    <collision><origin xyz="0.4 0 0"/><geometry><sphere radius="0"/></geometry></collision>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
    <joint name="j" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/></joint></robot>)";
}

StatusOr<std::shared_ptr<const kinematics::RobotModel>> LoadTwoMass(const std::string& mass) {
  kinematics::RobotSource source;
  source.urdf_xml = TwoMassUrdf(mass);
  source.name = "two";
  return kinematics::RobotModel::Load(source);
}

TEST(RobotModelInertials, AreReadWithTheContactPoints) {
  auto model = LoadTwoMass("3");
  ASSERT_TRUE(model.ok()) << model.status();
  const kinematics::Link& b = (*model)->links()[*(*model)->FindLink("b")];
  EXPECT_EQ(b.mass_kg, 3);
  EXPECT_EQ(b.p_LCm, Eigen::Vector3d(1, 0, 0));
  ASSERT_EQ(b.contact_points_L.size(), 2u);
  EXPECT_EQ(b.contact_points_L[0], Eigen::Vector3d(0.1, 0.2, -0.3));
  EXPECT_EQ(b.collision.size(), 1u);
  kinematics::KinematicsState state(**model);
  kinematics::ForwardKinematics(**model, Eigen::VectorXd::Constant(1, 0.5), &state);
  EXPECT_EQ(kinematics::TotalMass(**model), 4);
  // (1 kg at (0, 0, 1) + 3 kg at (1.5, 0, 0)) / 4 kg.
  EXPECT_LT((kinematics::CenterOfMass(**model, state) - Eigen::Vector3d(1.125, 0, 0.25)).norm(),
            1e-12);
}

TEST(RobotModelInertials, ANegativeMassIsRefusedNamingTheLink) {
  auto model = LoadTwoMass("-3");
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(ReasonOf(model.status()), "INVALID_INERTIAL");
  EXPECT_THAT(std::string(model.status().message()), ::testing::HasSubstr("link 'b'"));
}

TEST(SupportPolygon, IsTheHullOfTheGroundProjections) {
  auto square = MakeSupportPolygon({{0, 0, 0}, {1, 0, 0.1}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 0}});
  ASSERT_TRUE(square.ok()) << square.status();
  EXPECT_EQ(square->vertices.size(), 4u);
  EXPECT_NEAR(square->Depth({0.5, 0.5}), 0.5, 1e-12);
  EXPECT_NEAR(square->Depth({0.9, 0.5}), 0.1, 1e-12);
  EXPECT_NEAR(square->Depth({1.2, 0.5}), -0.2, 1e-12);
  auto line = MakeSupportPolygon({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}});
  ASSERT_FALSE(line.ok());
  EXPECT_EQ(ReasonOf(line.status()), "DEGENERATE_SUPPORT");
}

// The first two footsteps of the Fig. 8 walk (each foot planted once, each
// stepping once; the whole walk takes 8 s under ASan, trajopt-humanoid-bench
// --fig8 plans it) and every check the issue asks of a success.
TEST_F(Atlas, FootstepsKeepTheComOverTheFeetAndThePlantedFeetStill) {
  AtlasWalk walk = bench::Fig8Walk(*model_);
  walk.request.phases.resize(4);
  auto scene = PreparedScene::Build(walk.scene);
  ASSERT_TRUE(scene.ok());
  auto result = PlanHumanoid(*robot_, **scene, walk.request);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->success) << result->phases.back().message;
  const int phases = static_cast<int>(walk.request.phases.size());
  ASSERT_EQ(result->phases.size(), walk.request.phases.size());
  const int T = walk.request.plan.num_steps;
  ASSERT_EQ(result->trajectory.rows(), phases * (T - 1) + 1);
  for (int i = 0; i < phases; ++i) EXPECT_EQ(result->phases[i].first_waypoint, i * (T - 1));

  const auto inertials = UrdfInertials(urdf_);
  kinematics::KinematicsState state(*model_);
  for (size_t i = 0; i < result->phases.size(); ++i) {
    const HumanoidPhase& phase = walk.request.phases[i];
    const int first = result->phases[i].first_waypoint;
    const Eigen::VectorXd q0 = Full(result->trajectory.row(first).transpose());
    kinematics::ForwardKinematics(*model_, q0, &state);
    std::vector<int> support;
    std::vector<Eigen::Isometry3d> planted;
    for (const std::string& name : phase.support_links) {
      support.push_back(*model_->FindLink(name));
      planted.push_back(state.X_WL(support.back()));
    }
    auto polygon = MakeSupportPolygon(SupportPoints(*model_, state, support));
    ASSERT_TRUE(polygon.ok());
    for (int t = first; t < first + T; ++t) {
      const Eigen::VectorXd q = Full(result->trajectory.row(t).transpose());
      kinematics::ForwardKinematics(*model_, q, &state);
      for (size_t k = 0; k < support.size(); ++k) {
        const Eigen::Isometry3d& X = state.X_WL(support[k]);
        EXPECT_LT((X.translation() - planted[k].translation()).norm(), 1e-3) << phase.name << t;
        EXPECT_LT(So3Log(planted[k].linear().transpose() * X.linear()).norm(), 0.01);
      }
      if (t + 1 == first + T) continue;
      const Eigen::VectorXd next = Full(result->trajectory.row(t + 1).transpose());
      for (double a : {0.0, 0.25, 0.5, 0.75}) {
        const Eigen::Vector3d com = IndependentCom(*model_, inertials, (1 - a) * q + a * next);
        EXPECT_GE(polygon->Depth(com.head<2>()), 0) << phase.name << " step " << t << " + " << a;
      }
    }
  }
  std::vector<Eigen::VectorXd> full;
  for (int t = 0; t < result->trajectory.rows(); ++t) {
    full.push_back(Full(result->trajectory.row(t).transpose()));
  }
  auto v = collision::ValidateTrajectory(*robot_->validator, *(*scene)->validator, full);
  ASSERT_TRUE(v.ok());
  EXPECT_TRUE(v->collision_free);
}

void ExpectError(const StatusOr<HumanoidResult>& result, const std::string& reason,
                 const std::string& field) {
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReasonOf(result.status()), reason) << result.status();
  EXPECT_EQ(FieldOf(result.status()), field) << result.status();
}

TEST_F(Atlas, BadRequestsAreRefusedNamingTheField) {
  const AtlasWalk walk = bench::Fig8Walk(*model_);
  auto scene = PreparedScene::Build(walk.scene);
  ASSERT_TRUE(scene.ok());
  auto plan = [&](auto edit) {
    HumanoidRequest request = walk.request;
    edit(request);
    return PlanHumanoid(*robot_, **scene, request);
  };
  ExpectError(plan([](HumanoidRequest& r) { r.phases.clear(); }), "NO_PHASES", "phases");
  ExpectError(plan([](HumanoidRequest& r) { r.phases[1].support_links.clear(); }),
              "NO_SUPPORT_LINKS", "phases[1].support_links");
  ExpectError(plan([](HumanoidRequest& r) {
                r.phases[0].support_links = {"l_foot", "shoe"};
              }),
              "UNKNOWN_LINK", "phases[0].support_links");
  ExpectError(plan([](HumanoidRequest& r) { r.phases[2].support_links = {"pelvis"}; }),
              "NO_CONTACT_POINTS", "phases[2].support_links");
  ExpectError(plan([](HumanoidRequest& r) { r.phases[1].final_support_links = {"r_foot"}; }),
              "FINAL_SUPPORT_NOT_PLANTED", "phases[1].final_support_links");
  ExpectError(plan([](HumanoidRequest& r) { r.phases[1].targets[0].step = 99; }), "INVALID_STEP",
              "phases[1].targets.step");
  ExpectError(plan([](HumanoidRequest& r) { r.phases[1].targets[0].pose.link = "paw"; }),
              "UNKNOWN_LINK", "phases[1].targets.link");
  ExpectError(
      plan([](HumanoidRequest& r) { r.phases[1].targets[0].pose.position_weights(0) = -1; }),
      "INVALID_WEIGHT", "phases[1].targets.weights");
  ExpectError(plan([](HumanoidRequest& r) { r.stability_margin_m = -0.1; }), "INVALID_MARGIN",
              "stability_margin_m");
  ExpectError(plan([](HumanoidRequest& r) { r.plan.group = "legs"; }), "UNKNOWN_GROUP",
              "plan.group");
  ExpectError(plan([](HumanoidRequest& r) { r.plan.start.conservativeResize(3); }),
              "JOINT_COUNT_MISMATCH", "plan.start");
  ExpectError(plan([](HumanoidRequest& r) { r.nominal_posture.conservativeResize(5); }),
              "JOINT_COUNT_MISMATCH", "nominal_posture");
  ExpectError(plan([](HumanoidRequest& r) { r.nominal_posture(9) = INFINITY; }), "NON_FINITE_VALUE",
              "nominal_posture");
  ExpectError(plan([](HumanoidRequest& r) { r.posture_coeff = -1; }), "INVALID_WEIGHT",
              "posture_coeff");
  // Standing on the left foot alone, the COM between the feet is off it.
  ExpectError(plan([](HumanoidRequest& r) { r.phases[0].support_links = {"l_foot"}; }),
              "START_NOT_STABLE", "plan.start");
}

}  // namespace
}  // namespace trajopt::planning

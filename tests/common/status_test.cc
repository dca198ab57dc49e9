#include "engine/common/status.h"

#include <gtest/gtest.h>

namespace trajopt {
namespace {

TEST(Status, ReasonTravelsWithTheError) {
  Status s = InvalidArgument("URDF_PARSE_ERROR", "robot.urdf: bad XML");
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReasonOf(s), "URDF_PARSE_ERROR");
  EXPECT_EQ(s.message(), "robot.urdf: bad XML");
}

TEST(Status, OkStatusHasNoReason) { EXPECT_EQ(ReasonOf(absl::OkStatus()), ""); }

StatusOr<int> Half(int v) {
  if (v % 2 != 0) return InvalidArgument("ODD", "v is odd");
  return v / 2;
}

StatusOr<int> Quarter(int v) {
  TRAJOPT_ASSIGN_OR_RETURN(int h, Half(v));
  TRAJOPT_ASSIGN_OR_RETURN(int q, Half(h));
  return q;
}

TEST(Status, AssignOrReturnPropagatesTheFirstError) {
  EXPECT_EQ(*Quarter(8), 2);
  EXPECT_EQ(ReasonOf(Quarter(6).status()), "ODD");
}

}  // namespace
}  // namespace trajopt

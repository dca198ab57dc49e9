// How errors leave the service: the message as the client receives it.

#include "server/status_mapping.h"

#include <string>

#include <gtest/gtest.h>

#include "google/rpc/status.pb.h"

namespace trajopt::server {
namespace {

TEST(ClientMessage, KeepsShortValidTextAsItIs) {
  EXPECT_EQ(ClientMessage("scene object 'caf\xC3\xA9': box size must be positive"),
            "scene object 'caf\xC3\xA9': box size must be positive");
}

TEST(ClientMessage, ReplacesInvalidUtf8AndControlCharacters) {
  // A stray continuation byte, a truncated sequence, an overlong '/', a
  // surrogate, a newline and a NUL.
  const std::string bad =
      "a\x80"
      "b\xE2\x82"
      "c\xC0\xAF"
      "d\xED\xA0\x80"
      "e\nf";
  EXPECT_EQ(ClientMessage(bad + std::string(1, '\0')), "a?b??c??d???e?f?");
  EXPECT_EQ(ClientMessage("\xF0\x9F\x99\x82 \xE2\x82\xAC"), "\xF0\x9F\x99\x82 \xE2\x82\xAC");
}

TEST(ClientMessage, CutsLongTextAtACharacterBoundaryAndSaysHowMuchIsLeft) {
  std::string message = "x";
  for (int i = 0; i < 1000; ++i) message += "\xE2\x82\xAC";
  const std::string out = ClientMessage(message);
  // 1 + 341 * 3 = 1024 bytes kept, 659 characters (1977 bytes) left.
  EXPECT_EQ(out, message.substr(0, 1024) + " ... (1977 more bytes)");
}

TEST(ToGrpcStatus, SendsALongMessageCutInEveryPlaceItAppears) {
  const std::string id(20000, 'o');
  const grpc::Status status = ToGrpcStatus(
      InvalidArgument("INVALID_SHAPE_SIZE", "scene object '" + id + "': box size is zero"));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(status.error_message(),
            "scene object '" + std::string(1024 - 14, 'o') + " ... (19009 more bytes)");
  google::rpc::Status details;
  ASSERT_TRUE(details.ParseFromString(status.error_details()));
  EXPECT_EQ(details.message(), status.error_message());
  EXPECT_LT(status.error_details().size(), 2000u);
}

}  // namespace
}  // namespace trajopt::server

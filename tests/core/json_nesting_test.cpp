// The nesting scan every parse of user JSON runs first (core/json_nesting.h): the limit counted
// exactly, brackets inside strings and escapes ignored, the offset of the bracket that passes it.
#include "pliant/core/json_nesting.h"

#include <gtest/gtest.h>

#include <string>

namespace pliant::core {
namespace {

std::string Nested(int levels, const std::string& inner = "1") {
  return std::string(static_cast<std::size_t>(levels), '[') + inner +
         std::string(static_cast<std::size_t>(levels), ']');
}

TEST(JsonNesting, TheLimitItselfPassesOneMoreLevelIsRefusedAtItsBracket) {
  EXPECT_EQ(JsonNestingExceeded(Nested(kMaxJsonNesting)), -1);
  // Levels 1..64 open at offsets 0..63; level 65 at 64.
  EXPECT_EQ(JsonNestingExceeded(Nested(kMaxJsonNesting + 1)), kMaxJsonNesting);
  EXPECT_EQ(JsonNestingExceeded("{\"a\": {\"b\": [1]}}", 2), 12);
  EXPECT_EQ(JsonNestingExceeded("{\"a\": {\"b\": [1]}}", 3), -1);
}

TEST(JsonNesting, SiblingsDoNotAddUpOnlyDepthCounts) {
  std::string wide = "[";
  for (int i = 0; i < 10000; ++i) wide += (i ? ",[[1]]" : "[[1]]");
  wide += "]";
  EXPECT_EQ(JsonNestingExceeded(wide, 3), -1);
  EXPECT_EQ(JsonNestingExceeded(wide, 2), 2);
}

TEST(JsonNesting, BracketsInsideStringsAndEscapedQuotesAreText) {
  const std::string text = "{\"k\": \"[[[[{{{{ \\\" [[[[ \\\\\", \"m\": [1]}";
  EXPECT_EQ(JsonNestingExceeded(text, 2), -1);
  EXPECT_EQ(JsonNestingExceeded(text, 1), static_cast<long long>(text.find("[1]")));
}

TEST(JsonNesting, TheIssuesReproducersAreRefusedAtOnce) {
  // `{"shape":` 37,500 times and 100,000 nested arrays (issue 14: both overflowed the stack
  // when their value was printed into a message).
  std::string objects;
  for (int i = 0; i < 37500; ++i) objects += "{\"shape\":";
  objects += "1" + std::string(37500, '}');
  EXPECT_EQ(JsonNestingExceeded(objects), 9LL * kMaxJsonNesting);
  EXPECT_EQ(JsonNestingExceeded("{\"shape\": " + Nested(100000) + "}"), 10 + kMaxJsonNesting - 1);
  EXPECT_NE(JsonNestingRule().find("64 levels"), std::string::npos);
}

TEST(JsonNesting, UnbalancedOrNonJsonTextIsLeftToTheParser) {
  EXPECT_EQ(JsonNestingExceeded("]]]}}} not json"), -1);
  EXPECT_EQ(JsonNestingExceeded(""), -1);
  EXPECT_EQ(JsonNestingExceeded("\"an unterminated [[[[ string"), -1);
}

}  // namespace
}  // namespace pliant::core

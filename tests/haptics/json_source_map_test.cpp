// Line numbers of JSON values by pointer, for validation messages that name the line.

#include <gtest/gtest.h>

#include "pliant/haptics/json_source_map.h"

namespace pliant::haptics::internal {
namespace {

TEST(JsonSourceMap, RecordsTheLineOfEveryValue) {
  const std::string text =
      "{\n"
      "  \"name\": \"x\",\n"
      "  \"objects\": [\n"
      "    {\"mesh\": \"a.stl\",\n"
      "     \"contact\": {\"stiffness\": -5}},\n"
      "    {\"mesh\": \"b\\\"/c.stl\"}\n"
      "  ],\n"
      "  \"a/b\": 1\n"
      "}\n";
  const JsonSourceMap map = JsonSourceMap::Build(text);
  EXPECT_EQ(map.Line(""), 1);
  EXPECT_EQ(map.Line("/name"), 2);
  EXPECT_EQ(map.Line("/objects"), 3);
  EXPECT_EQ(map.Line("/objects/0"), 4);
  EXPECT_EQ(map.Line("/objects/0/contact/stiffness"), 5);
  EXPECT_EQ(map.Line("/objects/1/mesh"), 6);
  EXPECT_EQ(map.Line("/a~1b"), 8);
  // A missing member takes its nearest ancestor's line.
  EXPECT_EQ(map.Line("/objects/0/contact/damping"), 5);
  EXPECT_EQ(map.Line("/objects/7"), 3);
  EXPECT_EQ(Where("s.json", map, "/objects/1/mesh"), "s.json:6: ");
}

TEST(JsonSourceMap, MalformedTextGivesAPartialMapWithoutFailing) {
  const JsonSourceMap map = JsonSourceMap::Build("{\n \"a\": [1,\n 2,\n");
  EXPECT_EQ(map.Line("/a/1"), 3);
  EXPECT_EQ(JsonSourceMap::Build("").Line("/x"), 0);
  EXPECT_EQ(Where("s.json", JsonSourceMap::Build(""), "/x"), "s.json: ");
}

TEST(JsonSourceMap, LineOfOffsetCountsNewlinesBeforeTheByte) {
  const std::string text = "a\nb\nc";
  EXPECT_EQ(LineOfOffset(text, 1), 1);
  EXPECT_EQ(LineOfOffset(text, 3), 2);
  EXPECT_EQ(LineOfOffset(text, 5), 3);
}

}  // namespace
}  // namespace pliant::haptics::internal

// The constraint-file parser on its own (essgraph::constraint_json, no core): the values of the
// documented files, and the exact words of every refusal, which core's ParsePathJson / ParsePosesJson
// and the thin clients report as they are.
#include "essgraph/constraint_json/constraint_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace essgraph::constraint_json {
namespace {

struct Case {
  std::string json;
  std::string message;
};

TEST(ConstraintJson, ParsesThePathOfTheExamples) {
  const StatusOr<Path> r = ParsePath(R"({"points": [[0, 0, 0], [0, 0, 4], [2.5, 0, 8], [2.5, 0, 12]],
      "behaviours": [{"label": "walk", "from_m": 0, "to_m": 4}, {"label": "run", "from_m": 4}], "speed_mps": 1.5})");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->points.size(), 4u);
  EXPECT_EQ(r->points[2], (std::array<double, 3>{2.5, 0, 8}));
  ASSERT_EQ(r->behaviours.size(), 2u);
  EXPECT_EQ(r->behaviours[0].label, "walk");
  EXPECT_EQ(r->behaviours[0].from_m, 0);
  EXPECT_EQ(r->behaviours[0].to_m, 4.0);
  EXPECT_EQ(r->behaviours[1].label, "run");
  EXPECT_EQ(r->behaviours[1].from_m, 4);
  EXPECT_FALSE(r->behaviours[1].to_m.has_value());  // the path's end, as the caller measures it
  EXPECT_EQ(r->speed_mps, 1.5);
}

TEST(ConstraintJson, LeavesAbsentFieldsAbsent) {
  const StatusOr<Path> r = ParsePath(R"({"points": [[0, 0, 0], [3, 1, 4]]})");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->behaviours.empty());
  EXPECT_FALSE(r->speed_mps.has_value());
  const StatusOr<Poses> q = ParsePoses(R"({"poses": [{"frame": 3, "time_s": 0}]})");
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_FALSE(q->tolerance_s.has_value());
}

TEST(ConstraintJson, MeasuresTheHorizontalLength) {
  // x and z only (y is height): 5 + 5 = 10 m; one step of sqrt(2) exactly as sqrt(1 + 1).
  EXPECT_EQ(HorizontalLength({{0, 0, 0}, {3, 7, 4}, {6, -2, 8}}), 10.0);
  EXPECT_EQ(HorizontalLength({{0, 0, 0}, {1, 0, 1}}), std::sqrt(2.0));
  EXPECT_EQ(HorizontalLength({{1, 2, 3}}), 0.0);
}

TEST(ConstraintJson, ParsesThePosesOfTheExamples) {
  const StatusOr<Poses> r = ParsePoses(R"({"poses": [{"frame": 20, "time_s": 0.0}, {"mesh": "pose.obj", "time_s": 2},
      {"frame": 80, "time_s": 4.5}], "tolerance_s": 0.25})");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->poses.size(), 3u);
  EXPECT_EQ(r->poses[0].frame, 20);
  EXPECT_EQ(r->poses[0].time_s, 0.0);
  EXPECT_FALSE(r->poses[1].frame.has_value());
  EXPECT_EQ(r->poses[1].mesh, "pose.obj");
  EXPECT_EQ(r->poses[1].time_s, 2.0);
  EXPECT_EQ(r->poses[2].frame, 80);
  EXPECT_EQ(r->poses[2].time_s, 4.5);
  EXPECT_EQ(r->tolerance_s, 0.25);
}

TEST(ConstraintJson, RefusesBadPathsWithTheseWords) {
  std::string too_many = R"({"points": [)";
  for (std::size_t i = 0; i <= kMaxPathPoints; ++i) too_many += (i ? ",[" : "[") + std::to_string(i) + ",0,0]";
  too_many += "]}";
  const std::string two = R"("points": [[0,0,0],[0,0,2]])";
  for (const Case& c : std::vector<Case>{
           {"{", "path: not valid JSON at line 1, column 1 (byte 1)"},
           {"{\n\"points\": x}", "path: not valid JSON at line 2, column 11 (byte 13)"},
           {"[1, 2]", "path: expected a JSON object"},
           {R"({"points": 3})", "path: 'points' must be an array"},
           {R"({"behaviours": []})", "path: 'points' must be an array"},
           {R"({"points": [[0,0,0]]})", "path: 'points' needs at least 2 points, got 1"},
           {too_many, "path: 100001 points, at most 100000 are accepted (simplify the polyline)"},
           {R"({"points": [[0,0,0],[0,0]]})", "path: points[1] must be [x, y, z]"},
           {R"({"points": [[0,0,0],7]})", "path: points[1] must be [x, y, z]"},
           {R"({"points": [[0,0,0],[0,"a",1]]})", R"(path: points[1] must be a number, got "a")"},
           // nlohmann_json refuses a number out of double's range as a whole, before the finiteness check.
           {R"({"points": [[0,0,0],[0,0,1e999]]})", "path: not valid JSON (a number out of range)"},
           {R"({"points": [[0,0,0],[0,5,0]]})", "path: the points have no horizontal extent (length 0.000000 m)"},
           {R"({"points": [[0,0,0],[0,0,10000.5]]})", "path: length 10000.500000 m exceeds 10000.000000 m"},
           {"{" + two + R"(, "behaviours": {}})", "path: 'behaviours' must be an array"},
           {"{" + two + R"(, "behaviours": [{"from_m": 0}]})", "path: behaviours[0] needs a non-empty 'label'"},
           {"{" + two + R"(, "behaviours": [{"label": ""}]})", "path: behaviours[0] needs a non-empty 'label'"},
           {"{" + two + R"(, "behaviours": ["walk"]})", "path: behaviours[0] needs a non-empty 'label'"},
           {"{" + two + R"(, "behaviours": [{"label": "walk", "from_m": "0"}]})",
            R"(path: behaviours[0].from_m must be a number, got "0")"},
           {"{" + two + R"(, "behaviours": [{"label": "walk", "to_m": null}]})",
            "path: behaviours[0].to_m must be a number, got null"},
           {"{" + two + R"(, "behaviours": [{"label": "a"}, {"label": "walk", "from_m": 2, "to_m": 1}]})",
            "path: behaviours[1]: need 0 <= from_m < to_m, got 2.000000 .. 1.000000"},
           {"{" + two + R"(, "behaviours": [{"label": "walk", "from_m": 2}]})",
            "path: behaviours[0]: need 0 <= from_m < to_m, got 2.000000 .. 2.000000"},
           {"{" + two + R"(, "behaviours": [{"label": "walk", "from_m": -1}]})",
            "path: behaviours[0]: need 0 <= from_m < to_m, got -1.000000 .. 2.000000"},
           {"{" + two + R"(, "speed_mps": true})", "path: speed_mps must be a number, got true"},
           {"{" + two + R"(, "speed_mps": -1})", "path: speed_mps must be in [0, 20]"},
           {"{" + two + R"(, "speed_mps": 20.5})", "path: speed_mps must be in [0, 20]"}}) {
    const StatusOr<Path> r = ParsePath(c.json);
    EXPECT_EQ(r.status().message(), c.message) << c.json.substr(0, 80);
  }
  std::string many = "{" + two + R"(, "behaviours": [)";
  for (std::size_t i = 0; i <= kMaxBehaviours; ++i) many += std::string(i ? "," : "") + R"({"label": "walk"})";
  EXPECT_EQ(ParsePath(many + "]}").status().message(), "path: too many behaviours");
}

TEST(ConstraintJson, RefusesBadPosesWithTheseWords) {
  std::string too_many = R"({"poses": [)";
  for (std::size_t i = 0; i <= kMaxPoses; ++i) too_many += std::string(i ? "," : "") + R"({"frame": 1, "time_s": 1})";
  too_many += "]}";
  const std::string expected = R"(poses: expected {"poses": [...], "tolerance_s": ...})";
  for (const Case& c : std::vector<Case>{
           {"{", "poses: not valid JSON at line 1, column 1 (byte 1)"},
           {"[]", expected},
           {R"({"tolerance_s": 1})", expected},
           {R"({"poses": {}})", expected},
           {R"({"poses": []})", "poses: 'poses' is empty"},
           {too_many, "poses: at most 1000 poses"},
           {R"({"poses": [{"frame": 1, "time_s": 2}], "tolerance_s": "x"})",
            R"(poses: tolerance_s must be a number, got "x")"},
           {R"({"poses": [{"frame": 1, "time_s": 2}], "tolerance_s": 61})", "poses: tolerance_s must be in [0, 60]"},
           {R"({"poses": [{"frame": 1, "time_s": 2}], "tolerance_s": -0.5})", "poses: tolerance_s must be in [0, 60]"},
           {R"({"poses": [3]})", "poses: poses[0] must be an object"},
           {R"({"poses": [{"time_s": 1}]})", "poses: poses[0] needs exactly one of 'frame' or 'mesh'"},
           {R"({"poses": [{"frame": 1, "mesh": "a.obj", "time_s": 1}]})",
            "poses: poses[0] needs exactly one of 'frame' or 'mesh'"},
           {R"({"poses": [{"frame": -3, "time_s": 2}]})", "poses: poses[0].frame must be a non-negative integer"},
           {R"({"poses": [{"frame": 1.5, "time_s": 2}]})", "poses: poses[0].frame must be a non-negative integer"},
           {R"({"poses": [{"mesh": 4, "time_s": 2}]})", "poses: poses[0].mesh must be a file name"},
           {R"({"poses": [{"frame": 1}]})", "poses: poses[0] needs 'time_s'"},
           {R"({"poses": [{"frame": 1, "time_s": "1"}]})", R"(poses: poses[0].time_s must be a number, got "1")"},
           {R"({"poses": [{"frame": 1, "time_s": 3601}]})", "poses: poses[0].time_s must be in [0, 3600.000000]"},
           {R"({"poses": [{"frame": 1, "time_s": -1}]})", "poses: poses[0].time_s must be in [0, 3600.000000]"},
           {R"({"poses": [{"frame": 1, "time_s": 2}, {"frame": 2, "time_s": 2}]})",
            "poses: poses[1].time_s must be later than the previous pose's"}}) {
    const StatusOr<Poses> r = ParsePoses(c.json);
    EXPECT_EQ(r.status().message(), c.message) << c.json.substr(0, 80);
  }
}

TEST(ConstraintJson, ChecksEachMeshWhenItsNameIsRead) {
  std::vector<std::pair<std::size_t, std::string>> seen;
  auto check = [&](std::size_t i, const std::string& mesh) {
    seen.emplace_back(i, mesh);
    return mesh == "missing.obj" ? std::string("cannot open missing.obj") : std::string();
  };
  const StatusOr<Poses> ok = ParsePoses(R"({"poses": [{"mesh": "a.obj", "time_s": 0}, {"frame": 2, "time_s": 1},
      {"mesh": "b.off", "time_s": 2}]})",
                                        check);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(seen, (std::vector<std::pair<std::size_t, std::string>>{{0, "a.obj"}, {2, "b.off"}}));
  // The mesh's refusal comes before the pose's later fields are looked at (here a missing time_s).
  EXPECT_EQ(ParsePoses(R"({"poses": [{"mesh": "missing.obj"}]})", check).status().message(),
            "poses: poses[0].mesh: cannot open missing.obj");
  // Without a check the same file is refused for its time.
  EXPECT_EQ(ParsePoses(R"({"poses": [{"mesh": "missing.obj"}]})").status().message(), "poses: poses[0] needs 'time_s'");
}

}  // namespace
}  // namespace essgraph::constraint_json

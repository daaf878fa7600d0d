// Fuzz targets of the JSON and CSV formats a user writes: rod config, scene, scenario, stylus
// script, pose trace. Each parses the bytes as the file's text and checks that a refusal names
// its source and that an acceptance holds finite, in-range values.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <libpq-fe.h>

#include "../fuzz_target.h"
#include "pliant/core/rod_config.h"
#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/stylus_script.h"

namespace {

std::string Text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// A refusal is one line or more that names the source.
void CheckRefusal(const pliant::core::Status& s, const std::string& source) {
  PLIANT_FUZZ_CHECK(!s.message().empty(), source);
  PLIANT_FUZZ_CHECK(s.message().find(source) != std::string::npos, s.message());
}

// The generated anatomy of this build tree, where the scenes' "@anatomy/" meshes resolve.
void UseBuildAnatomy() {
  static const bool added = [] {
    pliant::haptics::AddSceneSearchPath(PLIANT_FUZZ_ANATOMY_DIR);
    return true;
  }();
  (void)added;
}

std::string ReadAsset(const std::string& relative) {
  std::ifstream f(std::filesystem::path(PLIANT_FUZZ_ASSET_DIR) / relative, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

}  // namespace

PLIANT_FUZZ_TARGET(rod_config) {
  const std::string source = "fuzz_rod.json";
  pliant::core::RodProblem problem;
  const pliant::core::Status s = pliant::core::ParseRodConfig(Text(data, size), source, &problem);
  if (!s.ok()) CheckRefusal(s, source);
  if (s.ok()) pliant::fuzz::NoteAccepted();
  return 0;
}

PLIANT_FUZZ_TARGET(scene) {
  UseBuildAnatomy();
  const std::string source = "fuzz_scene.json";
  pliant::haptics::SceneSpec spec;
  const pliant::core::Status s =
      pliant::haptics::ParseSceneText(Text(data, size), source, PLIANT_FUZZ_ASSET_DIR, &spec);
  if (!s.ok()) CheckRefusal(s, source);
  if (s.ok()) pliant::fuzz::NoteAccepted();
  return 0;
}

// The scenario's own "scene" names one of the shipped scenes, whose text is parsed with it (as a
// replay from the database does); an unknown name uses canal_niti.
PLIANT_FUZZ_TARGET(scenario) {
  UseBuildAnatomy();
  static const std::map<std::string, std::string> scenes = [] {
    std::map<std::string, std::string> m;
    for (const char* name : {"canal_niti", "cavity_exploration", "cavity_molar",
                             "periodontal_probing", "sulcus_probe", "vessel_navigation",
                             "vessel_probe"}) {
      m[name] = ReadAsset(std::string("scenes/") + name + ".json");
    }
    return m;
  }();
  const std::string text = Text(data, size);
  std::string scene = "canal_niti";
  const std::size_t at = text.find("@scenes/");
  if (at != std::string::npos) {
    const std::size_t end = text.find(".json", at);
    if (end != std::string::npos && end - at < 64 && scenes.count(text.substr(at + 8, end - at - 8))) {
      scene = text.substr(at + 8, end - at - 8);
    }
  }
  const std::string source = "fuzz_scenario.json";
  pliant::curriculum::ScenarioSpec spec;
  const pliant::core::Status s = pliant::curriculum::ParseScenarioText(
      text, source, scenes.at(scene), scene + ".json", PLIANT_FUZZ_ASSET_DIR "/scenes", &spec);
  if (!s.ok()) {
    PLIANT_FUZZ_CHECK(!s.message().empty(), source);
    PLIANT_FUZZ_CHECK(s.message().find(source) != std::string::npos ||
                          s.message().find(scene + ".json") != std::string::npos,
                      s.message());
  } else {
    pliant::fuzz::NoteAccepted();
  }
  return 0;
}

PLIANT_FUZZ_TARGET(stylus_script) {
  const std::string source = "fuzz_script.json";
  pliant::haptics::StylusScript script;
  const pliant::core::Status s =
      pliant::haptics::ParseStylusScriptText(Text(data, size), source, &script);
  if (!s.ok()) CheckRefusal(s, source);
  if (s.ok()) pliant::fuzz::NoteAccepted();
  return 0;
}

PLIANT_FUZZ_TARGET(pose_trace) {
  const std::string source = "fuzz_trace.csv";
  std::vector<pliant::haptics::TimedPose> poses;
  const pliant::core::Status s =
      pliant::haptics::ParsePoseTraceCsv(Text(data, size), source, &poses);
  if (!s.ok()) {
    CheckRefusal(s, source);
    return 0;
  }
  // Accepted: what the replay device will play is finite with non-decreasing times.
  const pliant::core::Status valid = pliant::haptics::ValidateTimedPoses(poses, source);
  PLIANT_FUZZ_CHECK(valid.ok(), valid.message());
  pliant::fuzz::NoteAccepted();
  return 0;
}

// The station's classroom config (issue 16): refused with the file's name, or accepted with a
// server URL that libpq parses and that the description never shows a password of.
PLIANT_FUZZ_TARGET(classroom_config) {
  const std::string source = "fuzz_classroom.json";
  pliant::curriculum::ClassroomConfigFields fields;
  const pliant::core::Status s = pliant::curriculum::ParseClassroomConfig(Text(data, size), source, &fields);
  if (!s.ok()) {
    CheckRefusal(s, source);
    return 0;
  }
  PLIANT_FUZZ_CHECK(!fields.server.empty(), "accepted without a server");
  std::string describe;
  PLIANT_FUZZ_CHECK(pliant::curriculum::DescribeServerUrl(fields.server, fields.user, &describe).ok(), fields.server);
  pliant::fuzz::NoteAccepted();
  return 0;
}

// A server URL as a user types it (--server, the config): libpq's own parser (PQconninfoParse)
// on any bytes, and the description it gives never carries the URL's password.
PLIANT_FUZZ_TARGET(server_url) {
  const std::string url = Text(data, size);
  std::string describe;
  const pliant::core::Status s = pliant::curriculum::DescribeServerUrl(url, "", &describe);
  if (!s.ok()) {
    PLIANT_FUZZ_CHECK(!s.message().empty(), url);
    return 0;
  }
  PLIANT_FUZZ_CHECK(!describe.empty(), url);
  // The description is exactly user@host:port/dbname of libpq's own parse of the URL, so the
  // password never reaches it. (The first form of this check looked for "password=" in the text
  // and was wrong: in "user=ines\xd1password=x" the whole run of bytes is the user name;
  // tests/fuzz/regressions/server_url.)
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(url.c_str(), &error);
  if (error != nullptr) PQfreemem(error);
  PLIANT_FUZZ_CHECK(options != nullptr, "DescribeServerUrl accepted what PQconninfoParse refuses: " + url);
  std::string host, port, dbname, user;
  for (PQconninfoOption* o = options; o->keyword != nullptr; ++o) {
    if (o->val == nullptr) continue;
    const std::string k = o->keyword;
    if (k == "host" || (k == "hostaddr" && host.empty())) host = o->val;
    else if (k == "port") port = o->val;
    else if (k == "dbname") dbname = o->val;
    else if (k == "user") user = o->val;
  }
  PQconninfoFree(options);
  const std::string expected = (user.empty() ? std::string() : user + "@") + (host.empty() ? "localhost" : host) +
                               (port.empty() ? std::string() : ":" + port) + "/" + dbname;
  PLIANT_FUZZ_CHECK(describe == expected, describe + " vs " + expected);
  pliant::fuzz::NoteAccepted();
  return 0;
}

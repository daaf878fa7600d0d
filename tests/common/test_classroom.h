#pragma once
// A classroom server database for a test: a fresh database on the PostgreSQL that ctest's fixture
// `classroom_server` starts (tests/CMakeLists.txt; PLIANT_TEST_PG_DIR names its directory),
// initialised by its owner. Each call makes its own database; account logins should start with
// `tag` (roles are cluster-wide).

#include <memory>
#include <random>
#include <string>

#include "pliant/curriculum/classroom.h"
#include "test_pg.h"

namespace pliant::test {

struct TestClassroom {
  std::string tag;                                         ///< unique per call: a login prefix
  curriculum::ServerAddress owner;                         ///< the database owner's address
  std::unique_ptr<curriculum::ClassroomServer> admin;      ///< connected as the owner, initialised
  std::string error;                                       ///< why there is none (empty: there is)
};

/// Makes the database "PREFIX_TAG"; `skip` is true (and the result empty) when no fixture server
/// is there, so the caller can GTEST_SKIP with the reason.
inline TestClassroom MakeTestClassroom(const std::string& prefix, bool* skip) {
  TestClassroom t;
  *skip = false;
  const std::string su = FixtureClusterUrl();
  if (su.empty()) {
    *skip = true;
    t.error = "no classroom server: run through ctest, whose fixture classroom_server starts one";
    return t;
  }
  t.tag = prefix.substr(0, 1) + std::to_string(std::random_device{}() % 100000000);
  const std::string db = prefix + "_" + t.tag;
  t.error = CreateDatabase(su, db);
  if (!t.error.empty()) return t;
  t.owner.url = WithDatabase(su, db);
  if (core::Status s = curriculum::ClassroomServer::Connect(t.owner, &t.admin); !s.ok()) {
    t.error = s.message();
    return t;
  }
  if (core::Status s = t.admin->Init(nullptr, nullptr); !s.ok()) t.error = s.message();
  return t;
}

}  // namespace pliant::test

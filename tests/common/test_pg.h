#pragma once
// The PostgreSQL cluster of ctest's fixture `classroom_server` (tests/CMakeLists.txt, started by
// scripts/pg-cluster; PLIANT_TEST_PG_DIR names its directory) and a database of a test's own on
// it. libpq only: for the tests that do not link the classroom client too.

#include <libpq-fe.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace pliant::test {

/// The fixture cluster's superuser URL (its directory's file `url`), or "" when there is none
/// (the test then skips: it runs through ctest).
inline std::string FixtureClusterUrl() {
  const char* pg = std::getenv("PLIANT_TEST_PG_DIR");
  if (pg == nullptr || !std::filesystem::exists(std::filesystem::path(pg) / "url")) return "";
  std::string url;
  std::getline(std::ifstream(std::filesystem::path(pg) / "url"), url);
  return url;
}

/// `url` with its database name replaced by `db`.
inline std::string WithDatabase(const std::string& url, const std::string& db) {
  return url.substr(0, url.rfind('/') + 1) + db;
}

/// CREATE DATABASE `db` on the cluster whose superuser URL is `superuser_url`: "" when done, else
/// libpq's message.
inline std::string CreateDatabase(const std::string& superuser_url, const std::string& db) {
  PGconn* c = PQconnectdb(superuser_url.c_str());
  std::string error;
  if (PQstatus(c) != CONNECTION_OK) {
    error = PQerrorMessage(c);
  } else {
    PGresult* r = PQexec(c, ("CREATE DATABASE " + db).c_str());
    if (PQresultStatus(r) != PGRES_COMMAND_OK) error = PQerrorMessage(c);
    PQclear(r);
  }
  PQfinish(c);
  return error;
}

}  // namespace pliant::test

// The classroom server client (classroom.h): libpq, the server schema and its migrations, accounts,
// the push protocol, and review reads. docs/DATABASE.md, "The classroom server", is the reference.

#include "pliant/curriculum/classroom.h"

#include "pliant/core/json_nesting.h"
#include "pliant/core/user_file.h"
#include "pliant/curriculum/scenario.h"

#include <libpq-fe.h>
#include <openssl/evp.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace pliant::curriculum {
namespace {

// Advisory lock key of the migrations: 'PLNT'.
constexpr std::int64_t kMigrationLock = 0x504C4E54;
// Chunks per push transaction: 50 chunks of 100 ticks are 5 s of recording (≈ 0.2-0.35 MB).
constexpr std::size_t kChunksPerTransaction = 50;

// Server schema v1 (docs/DATABASE.md). The group roles are cluster-wide and may exist already
// (another Pliant database in the same cluster, or two inits at once): creating one is skipped
// when it is there.
constexpr const char* kServerSchemaV1 = R"sql(
DO $$
DECLARE r text;
BEGIN
  FOREACH r IN ARRAY ARRAY['pliant_trainee', 'pliant_instructor', 'pliant_admin', 'pliant_station'] LOOP
    IF NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = r) THEN
      BEGIN
        EXECUTE format('CREATE ROLE %I NOLOGIN', r);
      EXCEPTION WHEN duplicate_object OR unique_violation THEN NULL;
      END;
    END IF;
  END LOOP;
END $$;

CREATE TABLE pliant_meta(key text PRIMARY KEY, value text NOT NULL);
INSERT INTO pliant_meta VALUES ('server_id', gen_random_uuid()::text);

CREATE TABLE accounts(
  login text PRIMARY KEY,
  kind text NOT NULL CHECK (kind IN ('trainee', 'instructor', 'admin', 'station')),
  created timestamptz NOT NULL DEFAULT now(),
  failed_sign_ins integer NOT NULL DEFAULT 0,
  last_failed timestamptz);

CREATE TABLE trainees(
  name text PRIMARY KEY CHECK (char_length(name) BETWEEN 1 AND 100),
  cohort text NOT NULL DEFAULT '' CHECK (char_length(cohort) <= 100),
  login text UNIQUE REFERENCES accounts(login) ON DELETE SET NULL,
  created timestamptz NOT NULL DEFAULT now());

CREATE TABLE instructor_cohorts(
  login text NOT NULL REFERENCES accounts(login) ON DELETE CASCADE,
  cohort text NOT NULL,
  PRIMARY KEY (login, cohort));

CREATE TABLE scenarios(
  hash text PRIMARY KEY,
  name text NOT NULL,
  title text NOT NULL DEFAULT '',
  type text NOT NULL DEFAULT '',
  content text NOT NULL,
  scene_content text NOT NULL DEFAULT '',
  author text NOT NULL DEFAULT current_user,
  added timestamptz NOT NULL DEFAULT now());
CREATE INDEX scenarios_name ON scenarios(name, added);

-- A station is its file's id and the account it pushes with: a station installed from a copied
-- disk image has its original's file id, under its own account.
CREATE TABLE stations(
  id uuid NOT NULL,
  login text NOT NULL DEFAULT current_user,
  first_seen timestamptz NOT NULL DEFAULT now(),
  last_seen timestamptz NOT NULL DEFAULT now(),
  clock_skew_s double precision NOT NULL DEFAULT 0,
  PRIMARY KEY (id, login));

CREATE TABLE sessions(
  uuid uuid PRIMARY KEY,
  station text NOT NULL DEFAULT current_user,
  station_id uuid NOT NULL,
  local_id bigint NOT NULL,
  trainee text NOT NULL REFERENCES trainees(name) ON UPDATE CASCADE,
  scenario_hash text NOT NULL REFERENCES scenarios(hash),
  started text NOT NULL,
  started_server timestamptz,
  ended text NOT NULL DEFAULT '',
  status text NOT NULL CHECK (status IN ('completed', 'aborted', 'interrupted')),
  device text NOT NULL DEFAULT '',
  realtime boolean NOT NULL DEFAULT false,
  rate_hz double precision NOT NULL CHECK (rate_hz > 0),
  script text NOT NULL DEFAULT '',
  ticks bigint NOT NULL DEFAULT 0,
  duration_s double precision NOT NULL DEFAULT 0,
  settings text NOT NULL DEFAULT '',
  run_json text NOT NULL DEFAULT '',
  has_score boolean NOT NULL DEFAULT false,
  total double precision CHECK (total >= 0 AND total <= 100),
  breakdown_json text NOT NULL DEFAULT '',
  quality_json text NOT NULL DEFAULT '',
  trustworthy boolean NOT NULL DEFAULT true,
  chunks integer NOT NULL CHECK (chunks >= 0),
  recorded_ticks bigint NOT NULL CHECK (recorded_ticks >= 0),
  recording_sha256 text NOT NULL,
  clock_skew_s double precision NOT NULL DEFAULT 0,
  complete boolean NOT NULL DEFAULT false,
  pushed timestamptz NOT NULL DEFAULT now(),
  completed timestamptz);
CREATE INDEX sessions_trainee ON sessions(trainee, started_server);
CREATE INDEX sessions_scenario ON sessions(scenario_hash, started_server);

CREATE TABLE events(
  session uuid NOT NULL REFERENCES sessions(uuid) ON DELETE CASCADE,
  idx integer NOT NULL CHECK (idx >= 0),
  kind text NOT NULL,
  time_s double precision NOT NULL,
  duration_s double precision NOT NULL,
  value double precision NOT NULL,
  detail text NOT NULL DEFAULT '',
  PRIMARY KEY (session, idx));

CREATE TABLE chunks(
  session uuid NOT NULL REFERENCES sessions(uuid) ON DELETE CASCADE,
  chunk integer NOT NULL CHECK (chunk >= 0),
  first_tick bigint NOT NULL CHECK (first_tick >= 0),
  ticks integer NOT NULL CHECK (ticks >= 1),
  data bytea NOT NULL,
  PRIMARY KEY (session, chunk));
-- The blobs are zstd already: no second compression.
ALTER TABLE chunks ALTER COLUMN data SET STORAGE EXTERNAL;

-- Grants per group; the rows within them by the policies below. The owner (who ran init) and
-- superusers bypass row-level security.
REVOKE ALL ON ALL TABLES IN SCHEMA public FROM PUBLIC;
GRANT SELECT ON pliant_meta, scenarios TO pliant_trainee, pliant_instructor, pliant_admin, pliant_station;
GRANT SELECT ON accounts TO pliant_trainee, pliant_instructor, pliant_station;
GRANT SELECT ON trainees, sessions, events, chunks TO pliant_trainee, pliant_instructor;
GRANT SELECT ON instructor_cohorts TO pliant_instructor;
GRANT INSERT ON scenarios TO pliant_instructor, pliant_station;
GRANT SELECT, INSERT ON trainees TO pliant_station;
GRANT SELECT, INSERT, UPDATE ON sessions, stations TO pliant_station;
GRANT SELECT, INSERT ON events, chunks TO pliant_station;
GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA public TO pliant_admin;

ALTER TABLE accounts ENABLE ROW LEVEL SECURITY;
CREATE POLICY own_account ON accounts FOR SELECT TO pliant_trainee, pliant_instructor, pliant_station
  USING (login = current_user);
CREATE POLICY admin_all ON accounts TO pliant_admin USING (true) WITH CHECK (true);

ALTER TABLE trainees ENABLE ROW LEVEL SECURITY;
CREATE POLICY trainee_self ON trainees FOR SELECT TO pliant_trainee USING (login = current_user);
CREATE POLICY instructor_cohorts ON trainees FOR SELECT TO pliant_instructor
  USING (cohort IN (SELECT c.cohort FROM instructor_cohorts c WHERE c.login = current_user));
CREATE POLICY station_all ON trainees TO pliant_station USING (true) WITH CHECK (true);
CREATE POLICY admin_all ON trainees TO pliant_admin USING (true) WITH CHECK (true);

ALTER TABLE instructor_cohorts ENABLE ROW LEVEL SECURITY;
CREATE POLICY instructor_self ON instructor_cohorts FOR SELECT TO pliant_instructor USING (login = current_user);
CREATE POLICY admin_all ON instructor_cohorts TO pliant_admin USING (true) WITH CHECK (true);

ALTER TABLE stations ENABLE ROW LEVEL SECURITY;
CREATE POLICY station_own ON stations TO pliant_station USING (login = current_user) WITH CHECK (login = current_user);
CREATE POLICY admin_all ON stations TO pliant_admin USING (true) WITH CHECK (true);

-- A session is readable by its trainee and by the instructors of its trainee's cohort once it is
-- complete; a station sees and writes only the sessions it pushed.
ALTER TABLE sessions ENABLE ROW LEVEL SECURITY;
CREATE POLICY trainee_own ON sessions FOR SELECT TO pliant_trainee
  USING (complete AND trainee IN (SELECT t.name FROM trainees t WHERE t.login = current_user));
CREATE POLICY instructor_cohorts ON sessions FOR SELECT TO pliant_instructor
  USING (complete AND trainee IN (SELECT t.name FROM trainees t JOIN instructor_cohorts c ON c.cohort = t.cohort
                                  WHERE c.login = current_user));
CREATE POLICY station_own ON sessions TO pliant_station USING (station = current_user) WITH CHECK (station = current_user);
CREATE POLICY admin_all ON sessions TO pliant_admin USING (true) WITH CHECK (true);

-- Events and chunks: visible and writable exactly when their session is (its policies apply to the
-- subquery for the same user).
ALTER TABLE events ENABLE ROW LEVEL SECURITY;
CREATE POLICY readers ON events FOR SELECT TO pliant_trainee, pliant_instructor
  USING (session IN (SELECT s.uuid FROM sessions s));
CREATE POLICY station_own ON events TO pliant_station
  USING (session IN (SELECT s.uuid FROM sessions s)) WITH CHECK (session IN (SELECT s.uuid FROM sessions s));
CREATE POLICY admin_all ON events TO pliant_admin USING (true) WITH CHECK (true);

ALTER TABLE chunks ENABLE ROW LEVEL SECURITY;
CREATE POLICY readers ON chunks FOR SELECT TO pliant_trainee, pliant_instructor
  USING (session IN (SELECT s.uuid FROM sessions s));
CREATE POLICY station_own ON chunks TO pliant_station
  USING (session IN (SELECT s.uuid FROM sessions s)) WITH CHECK (session IN (SELECT s.uuid FROM sessions s));
CREATE POLICY admin_all ON chunks TO pliant_admin USING (true) WITH CHECK (true);

-- Functions. SECURITY DEFINER runs them as the owner; each checks the caller (session_user) itself.
CREATE FUNCTION pliant_is_admin() RETURNS boolean LANGUAGE sql STABLE SECURITY DEFINER
  SET search_path = public, pg_temp AS $f$
  SELECT pg_has_role(session_user, 'pliant_admin', 'MEMBER')
      OR (SELECT rolsuper FROM pg_roles WHERE rolname = session_user)
      OR session_user = (SELECT pg_get_userbyid(datdba) FROM pg_database WHERE datname = current_database())
$f$;

CREATE FUNCTION pliant_add_account(p_login text, p_kind text, p_verifier text, p_trainee text, p_cohort text)
  RETURNS void LANGUAGE plpgsql SECURITY DEFINER SET search_path = public, pg_temp AS $f$
BEGIN
  IF NOT pliant_is_admin() THEN
    RAISE EXCEPTION 'only an administrator adds accounts (% is not one)', session_user
      USING ERRCODE = 'insufficient_privilege';
  END IF;
  IF p_kind IS NULL OR p_kind NOT IN ('trainee', 'instructor', 'admin', 'station') THEN
    RAISE EXCEPTION 'account kind "%" is not trainee, instructor, admin or station', p_kind;
  END IF;
  IF p_login IS NULL OR octet_length(p_login) NOT BETWEEN 1 AND 63 OR p_login ~ '[[:cntrl:]]' THEN
    RAISE EXCEPTION 'a login must have 1..63 bytes and no control characters';
  END IF;
  IF p_login LIKE 'pliant\_%' OR p_login LIKE 'pg\_%' THEN
    RAISE EXCEPTION 'login "%" is reserved (pliant_* and pg_* are the server''s own roles)', p_login;
  END IF;
  IF p_verifier IS NULL OR p_verifier NOT LIKE 'SCRAM-SHA-256$%' THEN
    RAISE EXCEPTION 'the password must arrive as a SCRAM-SHA-256 verifier, never in clear';
  END IF;
  IF EXISTS (SELECT 1 FROM pg_roles WHERE rolname = p_login) THEN
    RAISE EXCEPTION 'login "%" exists already', p_login USING ERRCODE = 'duplicate_object';
  END IF;
  EXECUTE format('CREATE ROLE %I LOGIN PASSWORD %L IN ROLE %I', p_login, p_verifier, 'pliant_' || p_kind);
  EXECUTE format('GRANT CONNECT ON DATABASE %I TO %I', current_database(), p_login);
  INSERT INTO accounts(login, kind) VALUES (p_login, p_kind);
  IF p_kind = 'trainee' THEN
    INSERT INTO trainees(name, cohort, login) VALUES (coalesce(nullif(p_trainee, ''), p_login), coalesce(p_cohort, ''), p_login)
      ON CONFLICT (name) DO UPDATE SET login = excluded.login,
        cohort = CASE WHEN excluded.cohort = '' THEN trainees.cohort ELSE excluded.cohort END;
  END IF;
END $f$;

CREATE FUNCTION pliant_assign_cohort(p_login text, p_cohort text) RETURNS void LANGUAGE plpgsql
  SECURITY DEFINER SET search_path = public, pg_temp AS $f$
BEGIN
  IF NOT pliant_is_admin() THEN
    RAISE EXCEPTION 'only an administrator assigns cohorts (% is not one)', session_user
      USING ERRCODE = 'insufficient_privilege';
  END IF;
  IF NOT EXISTS (SELECT 1 FROM accounts WHERE login = p_login AND kind = 'instructor') THEN
    RAISE EXCEPTION 'no instructor account "%"', p_login;
  END IF;
  INSERT INTO instructor_cohorts(login, cohort) VALUES (p_login, p_cohort) ON CONFLICT DO NOTHING;
END $f$;

-- A station counts a refused sign-in (the server itself cannot: authentication fails before any SQL).
CREATE FUNCTION pliant_count_failed_sign_in(p_login text) RETURNS void LANGUAGE sql
  SECURITY DEFINER SET search_path = public, pg_temp AS $f$
  UPDATE accounts SET failed_sign_ins = failed_sign_ins + 1, last_failed = now() WHERE login = p_login
$f$;

-- What a station may know of a session another station pushed: whether it is there, complete,
-- whose, and its recording's checksum, never its content.
CREATE FUNCTION pliant_session_state(p_uuid uuid, OUT present boolean, OUT complete boolean,
                                     OUT station text, OUT chunks bigint, OUT sha256 text)
  LANGUAGE sql STABLE SECURITY DEFINER SET search_path = public, pg_temp AS $f$
  SELECT s.uuid IS NOT NULL, coalesce(s.complete, false), coalesce(s.station, ''),
         (SELECT count(*) FROM chunks c WHERE c.session = p_uuid),
         coalesce((SELECT encode(sha256(coalesce(string_agg(c.data, ''::bytea ORDER BY c.chunk), ''::bytea)), 'hex')
                   FROM chunks c WHERE c.session = p_uuid), '')
  FROM (SELECT 1) one LEFT JOIN sessions s ON s.uuid = p_uuid
$f$;

REVOKE ALL ON FUNCTION pliant_is_admin(), pliant_add_account(text, text, text, text, text),
  pliant_assign_cohort(text, text), pliant_count_failed_sign_in(text), pliant_session_state(uuid) FROM PUBLIC;
GRANT EXECUTE ON FUNCTION pliant_is_admin() TO pliant_trainee, pliant_instructor, pliant_admin, pliant_station;
GRANT EXECUTE ON FUNCTION pliant_add_account(text, text, text, text, text), pliant_assign_cohort(text, text)
  TO pliant_admin;
GRANT EXECUTE ON FUNCTION pliant_count_failed_sign_in(text), pliant_session_state(uuid) TO pliant_station;
)sql";

// Schema v2: a user sets their own password (an admin anyone's), as a SCRAM verifier again.
constexpr const char* kServerSchemaV2 = R"sql(
CREATE FUNCTION pliant_set_password(p_login text, p_verifier text) RETURNS void LANGUAGE plpgsql
  SECURITY DEFINER SET search_path = public, pg_temp AS $f$
BEGIN
  IF p_login IS DISTINCT FROM session_user AND NOT pliant_is_admin() THEN
    RAISE EXCEPTION 'only an administrator sets another account''s password (% is not one)', session_user
      USING ERRCODE = 'insufficient_privilege';
  END IF;
  IF NOT EXISTS (SELECT 1 FROM accounts WHERE login = p_login) THEN
    RAISE EXCEPTION 'no account "%"', p_login;
  END IF;
  IF p_verifier IS NULL OR p_verifier NOT LIKE 'SCRAM-SHA-256$%' THEN
    RAISE EXCEPTION 'the password must arrive as a SCRAM-SHA-256 verifier, never in clear';
  END IF;
  EXECUTE format('ALTER ROLE %I PASSWORD %L', p_login, p_verifier);
END $f$;
REVOKE ALL ON FUNCTION pliant_set_password(text, text) FROM PUBLIC;
GRANT EXECUTE ON FUNCTION pliant_set_password(text, text)
  TO pliant_trainee, pliant_instructor, pliant_admin, pliant_station;
)sql";

constexpr const char* kServerMigrations[] = {kServerSchemaV1, kServerSchemaV2};
static_assert(sizeof(kServerMigrations) / sizeof(kServerMigrations[0]) == kServerSchemaVersion,
              "one migration per server schema version");

struct ResultCloser {
  void operator()(PGresult* r) const { PQclear(r); }
};
using Result = std::unique_ptr<PGresult, ResultCloser>;

// A parameter: text, or binary (bytea), or NULL.
struct Param {
  std::string value;
  bool binary = false;
  bool null = false;
};
Param Text(std::string v) { return Param{std::move(v), false, false}; }
Param Int(std::int64_t v) { return Param{std::to_string(v), false, false}; }
Param Bool(bool v) { return Param{v ? "true" : "false", false, false}; }
Param Real(double v) {
  char b[40];
  std::snprintf(b, sizeof(b), "%.17g", v);
  return Param{b, false, false};
}
// The first line of libpq's message (it ends in a newline and may carry DETAIL lines).
std::string FirstLine(const char* message) {
  std::string s = message != nullptr ? message : "";
  if (const std::size_t eol = s.find('\n'); eol != std::string::npos) s.resize(eol);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

bool Ok(const Result& r) {
  const ExecStatusType t = PQresultStatus(r.get());
  return t == PGRES_COMMAND_OK || t == PGRES_TUPLES_OK;
}

}  // namespace

core::Status DescribeServerUrl(const std::string& url, const std::string& user_override, std::string* describe) {
  describe->clear();
  if (url.empty()) return core::Status::Error("server URL is empty");
  if (url.find('\0') != std::string::npos) return core::Status::Error("server URL contains a NUL byte");
  // What to call the server in messages: user@host:port/dbname, from libpq's own parse of the URL.
  char* parse_error = nullptr;
  PQconninfoOption* parsed = PQconninfoParse(url.c_str(), &parse_error);
  if (parsed == nullptr) {
    std::string why = FirstLine(parse_error);
    if (parse_error != nullptr) PQfreemem(parse_error);
    return core::Status::Error("server URL is not a PostgreSQL connection string: " +
                               (why.empty() ? std::string("out of memory") : why));
  }
  std::string host, port, dbname, user = user_override;
  for (PQconninfoOption* o = parsed; o->keyword != nullptr; ++o) {
    if (o->val == nullptr) continue;
    if (std::strcmp(o->keyword, "host") == 0 || (std::strcmp(o->keyword, "hostaddr") == 0 && host.empty())) host = o->val;
    else if (std::strcmp(o->keyword, "port") == 0) port = o->val;
    else if (std::strcmp(o->keyword, "dbname") == 0) dbname = o->val;
    else if (std::strcmp(o->keyword, "user") == 0 && user.empty()) user = o->val;
  }
  PQconninfoFree(parsed);
  *describe = (user.empty() ? std::string() : user + "@") + (host.empty() ? "localhost" : host) +
              (port.empty() ? std::string() : ":" + port) + "/" + dbname;
  return core::Status::Ok();
}

core::Status ParseClassroomConfig(const std::string& text, const std::string& source, ClassroomConfigFields* out) {
  *out = ClassroomConfigFields();
  if (core::JsonNestingExceeded(text) >= 0) return core::Status::Error(source + ": " + core::JsonNestingRule());
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return core::Status::Error(source + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object()) return core::Status::Error(source + ": the classroom config must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    std::string* field = key == "server" ? &out->server : key == "user" ? &out->user
                         : key == "password_file" ? &out->password_file : nullptr;
    if (field == nullptr)
      return core::Status::Error(source + ": unknown field \"" + key + "\" (known: server, user, password_file)");
    if (!value.is_string() || value.get<std::string>().empty())
      return core::Status::Error(source + ": \"" + key + "\" must be a non-empty string");
    *field = value.get<std::string>();
  }
  if (out->server.empty()) return core::Status::Error(source + ": \"server\" is required (the classroom server's URL)");
  std::string describe;
  if (core::Status s = DescribeServerUrl(out->server, out->user, &describe); !s.ok())
    return core::Status::Error(source + ": \"server\": " + s.message());
  return core::Status::Ok();
}

const char* AccountKindName(AccountKind kind) {
  switch (kind) {
    case AccountKind::kTrainee: return "trainee";
    case AccountKind::kInstructor: return "instructor";
    case AccountKind::kAdmin: return "admin";
    case AccountKind::kStation: return "station";
  }
  return "trainee";
}

bool ParseAccountKind(const std::string& name, AccountKind* out) {
  for (AccountKind k : {AccountKind::kTrainee, AccountKind::kInstructor, AccountKind::kAdmin, AccountKind::kStation}) {
    if (name == AccountKindName(k)) {
      *out = k;
      return true;
    }
  }
  return false;
}

std::string RecordingSha256(const std::vector<ChunkRow>& chunks) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  for (const ChunkRow& c : chunks) EVP_DigestUpdate(ctx, c.data.data(), c.data.size());
  EVP_DigestFinal_ex(ctx, digest, &length);
  EVP_MD_CTX_free(ctx);
  static const char* kHex = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  return hex;
}

struct ClassroomServer::Impl {
  PGconn* conn = nullptr;
  std::string describe;
  bool chunk_prepared = false;
  double clock_offset_s = 0.0;
  std::string server_id;  // pliant_meta.server_id, read once (it never changes)
  std::string me;         // session_user, read once

  ~Impl() {
    if (conn != nullptr) PQfinish(conn);
  }
  core::Status Error(const std::string& message) const {
    return core::Status::Error("server " + describe + ": " + message);
  }
  core::Status Failed(const std::string& context, const PGresult* r) const {
    std::string message = r != nullptr ? FirstLine(PQresultErrorMessage(r)) : "";
    if (message.empty()) message = FirstLine(PQerrorMessage(conn));
    return Error(context + ": " + message);
  }
  Result Run(const std::string& sql, const std::vector<Param>& params = {}) {
    std::vector<const char*> values(params.size());
    std::vector<int> lengths(params.size()), formats(params.size());
    for (std::size_t i = 0; i < params.size(); ++i) {
      values[i] = params[i].null ? nullptr : params[i].value.data();
      lengths[i] = static_cast<int>(params[i].value.size());
      formats[i] = params[i].binary ? 1 : 0;
    }
    return Result(PQexecParams(conn, sql.c_str(), static_cast<int>(params.size()), nullptr, values.data(),
                               lengths.data(), formats.data(), 0));
  }
  core::Status Exec(const std::string& context, const std::string& sql, const std::vector<Param>& params = {},
                    Result* out = nullptr) {
    Result r = Run(sql, params);
    if (!Ok(r)) return Failed(context, r.get());
    if (out != nullptr) *out = std::move(r);
    return core::Status::Ok();
  }
  // A transaction that rolls back unless committed.
  struct Tx {
    Impl* m;
    bool open = false;
    ~Tx() {
      if (open) Result(PQexec(m->conn, "ROLLBACK"));
    }
    core::Status Begin(const std::string& context) {
      core::Status s = m->Exec(context, "BEGIN");
      open = s.ok();
      return s;
    }
    core::Status Commit(const std::string& context) {
      open = false;
      return m->Exec(context, "COMMIT");
    }
  };
  core::Status PushScenario(const ScenarioRow& row, bool* inserted);
  // Whether the Pliant schema is there: a scan of the catalog, not to_regclass, which takes no
  // lock and so may miss a table another init committed a moment ago (it did, in a test).
  core::Status SchemaExists(const std::string& context, bool* exists) {
    Result r;
    core::Status s = Exec(context,
                          "SELECT EXISTS (SELECT 1 FROM pg_catalog.pg_tables WHERE schemaname = 'public' AND "
                          "tablename = 'pliant_meta')",
                          {}, &r);
    if (s.ok()) *exists = PQgetvalue(r.get(), 0, 0)[0] == 't';
    return s;
  }
};

ClassroomServer::ClassroomServer() : impl_(std::make_unique<Impl>()) {}
ClassroomServer::~ClassroomServer() = default;
const std::string& ClassroomServer::describe() const { return impl_->describe; }
pg_conn* ClassroomServer::handle() { return impl_->conn; }
bool ClassroomServer::connected() const { return impl_->conn != nullptr && PQstatus(impl_->conn) == CONNECTION_OK; }
void ClassroomServer::set_clock_offset_s(double offset_s) { impl_->clock_offset_s = offset_s; }

core::Status ClassroomServer::Connect(const ServerAddress& address, std::unique_ptr<ClassroomServer>* out,
                                      ConnectFailure* failure) {
  out->reset();
  if (failure != nullptr) *failure = ConnectFailure::kOther;
  if (address.url.empty()) return core::Status::Error("server: no URL (give --server URL or set it in the classroom config)");
  std::unique_ptr<ClassroomServer> server(new ClassroomServer());
  Impl& m = *server->impl_;
  if (core::Status s = DescribeServerUrl(address.url, address.user, &m.describe); !s.ok()) return s;
  // Later keywords override the URL's (expand_dbname = 1); a network cut is noticed within ~10 s
  // (TCP keepalives and tcp_user_timeout) instead of hanging a push.
  const std::string timeout = std::to_string(address.connect_timeout_s > 0 ? address.connect_timeout_s : 5);
  std::vector<const char*> keys = {"dbname", "connect_timeout", "application_name", "keepalives",
                                   "keepalives_idle", "keepalives_interval", "keepalives_count",
                                   "tcp_user_timeout", "client_encoding", "options"};
  // Only UTF-8 text crosses; times are UTC; no statement runs longer than 2 minutes.
  std::vector<const char*> values = {address.url.c_str(), timeout.c_str(), "pliant", "1", "5", "2", "3", "10000",
                                     "UTF8", "-c TimeZone=UTC -c statement_timeout=120s"};
  if (!address.user.empty()) {
    keys.push_back("user");
    values.push_back(address.user.c_str());
  }
  if (!address.password.empty()) {
    keys.push_back("password");
    values.push_back(address.password.c_str());
  }
  keys.push_back(nullptr);
  values.push_back(nullptr);
  m.conn = PQconnectdbParams(keys.data(), values.data(), 1);
  if (m.conn == nullptr) return m.Error("cannot connect (out of memory)");
  if (PQstatus(m.conn) != CONNECTION_OK) {
    const std::string why = FirstLine(PQerrorMessage(m.conn));
    if (failure != nullptr) {
      if (why.find("password authentication failed") != std::string::npos ||
          why.find("no password supplied") != std::string::npos)
        *failure = ConnectFailure::kBadPassword;
      else if (why.find("Connection refused") != std::string::npos || why.find("timeout") != std::string::npos ||
               why.find("could not connect") != std::string::npos || why.find("No route") != std::string::npos ||
               why.find("could not translate host name") != std::string::npos)
        *failure = ConnectFailure::kUnreachable;
    }
    return m.Error("cannot connect: " + why);
  }
  if (failure != nullptr) *failure = ConnectFailure::kNone;
  *out = std::move(server);
  return core::Status::Ok();
}

core::Status ClassroomServer::Init(int* from_version, int* to_version) {
  Impl& m = *impl_;
  // One init at a time, across all its migrations (a session lock, released at the end or when
  // the connection goes): a second init waits and finds the schema current.
  core::Status s = m.Exec("init: taking the migration lock", "SELECT pg_advisory_lock($1)", {Int(kMigrationLock)});
  if (!s.ok()) return s;
  struct Unlock {
    Impl* m;
    ~Unlock() { m->Run("SELECT pg_advisory_unlock($1)", {Int(kMigrationLock)}); }
  } unlock{&m};
  for (;;) {
    Impl::Tx tx{&m};
    s = tx.Begin("init");
    if (!s.ok()) return s;
    Result r;
    bool exists = false;
    s = m.SchemaExists("init: reading the schema version", &exists);
    if (!s.ok()) return s;
    int version = 0;
    if (exists) {
      s = m.Exec("init: reading the schema version",
                 "SELECT coalesce((SELECT value FROM pliant_meta WHERE key = 'schema_version'), '1')", {}, &r);
      if (!s.ok()) return s;
      version = std::atoi(PQgetvalue(r.get(), 0, 0));
    }
    if (from_version != nullptr && *from_version < 0) *from_version = version;
    if (version > kServerSchemaVersion)
      return m.Error("schema version " + std::to_string(version) + " is newer than this build's " +
                     std::to_string(kServerSchemaVersion) + " (use a newer Pliant)");
    if (version == kServerSchemaVersion) {
      if (to_version != nullptr) *to_version = version;
      return tx.Commit("init");
    }
    const std::string next = std::to_string(version + 1);
    Result mr(PQexec(m.conn, kServerMigrations[version]));
    if (!Ok(mr)) return m.Failed("init: migrating to schema v" + next, mr.get());
    s = m.Exec("init: stamping schema v" + next,
               "INSERT INTO pliant_meta VALUES ('schema_version', $1) "
               "ON CONFLICT (key) DO UPDATE SET value = excluded.value",
               {Text(next)});
    if (!s.ok()) return s;
    s = tx.Commit("init: migrating to schema v" + next);
    if (!s.ok()) return s;
  }
}

core::Status ClassroomServer::ServerId(std::string* out) {
  Impl& m = *impl_;
  if (m.server_id.empty()) {
    Result r;
    core::Status s = m.Exec("reading the server id", "SELECT value FROM pliant_meta WHERE key = 'server_id'", {}, &r);
    if (!s.ok()) {
      if (s.message().find("does not exist") != std::string::npos)
        return m.Error("not a Pliant classroom server (run pliant server init URL first)");
      return s;
    }
    if (PQntuples(r.get()) != 1) return m.Error("pliant_meta has no server_id (the schema is damaged)");
    m.server_id = PQgetvalue(r.get(), 0, 0);
  }
  *out = m.server_id;
  return core::Status::Ok();
}

core::Status ClassroomServer::Status(ServerStatus* out) {
  Impl& m = *impl_;
  *out = ServerStatus();
  const auto t0 = std::chrono::steady_clock::now();
  Result r;
  core::Status s = m.Exec("status", "SELECT 1", {}, &r);
  if (!s.ok()) return s;
  out->round_trip_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  out->server_version = PQparameterStatus(m.conn, "server_version") != nullptr
                            ? PQparameterStatus(m.conn, "server_version") : "";
  out->tls = PQsslInUse(m.conn) != 0;
  s = m.Exec("status",
             "SELECT session_user, "
             "(SELECT rolsuper FROM pg_roles WHERE rolname = session_user) OR "
             "session_user = (SELECT pg_get_userbyid(datdba) FROM pg_database WHERE datname = current_database())",
             {}, &r);
  if (!s.ok()) return s;
  out->user = PQgetvalue(r.get(), 0, 0);
  const bool owner = PQgetvalue(r.get(), 0, 1)[0] == 't';
  bool initialised = false;
  s = m.SchemaExists("status", &initialised);
  if (!s.ok()) return s;
  if (owner) out->kind = "owner";
  if (!initialised) return core::Status::Ok();
  s = m.Exec("status", "SELECT coalesce((SELECT value FROM pliant_meta WHERE key = 'schema_version'), '1'), "
                       "(SELECT value FROM pliant_meta WHERE key = 'server_id')", {}, &r);
  if (!s.ok()) return s;
  out->schema_version = std::atoi(PQgetvalue(r.get(), 0, 0));
  out->server_id = PQgetvalue(r.get(), 0, 1);
  if (!owner) {
    for (const char* k : {"trainee", "instructor", "admin", "station"}) {
      s = m.Exec("status", "SELECT pg_has_role(session_user, $1, 'MEMBER')", {Text(std::string("pliant_") + k)}, &r);
      if (!s.ok()) return s;
      if (PQgetvalue(r.get(), 0, 0)[0] == 't') {
        out->kind = k;
        break;
      }
    }
  }
  // Counts of what this user may read: a count the user has no grant for is left 0.
  struct Count {
    const char* sql;
    std::int64_t* field;
  };
  const Count counts[] = {
      {"SELECT count(*) FROM trainees", &out->trainees},
      {"SELECT count(*) FROM accounts", &out->accounts},
      {"SELECT count(*) FROM scenarios", &out->scenarios},
      {"SELECT count(*) FROM stations", &out->stations},
      {"SELECT count(*) FROM sessions WHERE complete", &out->sessions},
      {"SELECT count(*) FROM sessions WHERE NOT complete", &out->sessions_incomplete},
      {"SELECT count(*), coalesce(sum(octet_length(data)), 0) FROM chunks", &out->chunks},
      {"SELECT coalesce(sum(failed_sign_ins), 0) FROM accounts", &out->failed_sign_ins},
  };
  for (const Count& c : counts) {
    Result cr = m.Run(std::string("SELECT * FROM (") + c.sql + ") q");
    if (!Ok(cr)) {
      if (std::strcmp(PQresultErrorField(cr.get(), PG_DIAG_SQLSTATE) ? PQresultErrorField(cr.get(), PG_DIAG_SQLSTATE) : "", "42501") == 0)
        continue;  // permission denied: not this account's to count
      return m.Failed("status: counting", cr.get());
    }
    *c.field = std::atoll(PQgetvalue(cr.get(), 0, 0));
    if (c.field == &out->chunks) out->recording_bytes = std::atoll(PQgetvalue(cr.get(), 0, 1));
  }
  return core::Status::Ok();
}

core::Status ClassroomServer::AddAccount(const std::string& login, AccountKind kind, const std::string& password,
                                         const std::string& trainee, const std::string& cohort) {
  Impl& m = *impl_;
  if (password.size() < 8) return m.Error("account \"" + login + "\": the password must have at least 8 characters");
  if (kind == AccountKind::kTrainee) {
    core::Status v = ValidateTraineeName(trainee.empty() ? login : trainee, cohort);
    if (!v.ok()) return m.Error("account \"" + login + "\": " + v.message());
  }
  // The SCRAM-SHA-256 verifier, computed here: the clear password never leaves this process.
  char* verifier = PQencryptPasswordConn(m.conn, password.c_str(), login.c_str(), "scram-sha-256");
  if (verifier == nullptr) return m.Error("account \"" + login + "\": cannot hash the password: " + FirstLine(PQerrorMessage(m.conn)));
  const std::string v = verifier;
  PQfreemem(verifier);
  return m.Exec("adding account \"" + login + "\"", "SELECT pliant_add_account($1, $2, $3, $4, $5)",
                {Text(login), Text(AccountKindName(kind)), Text(v), Text(trainee), Text(cohort)});
}

core::Status ClassroomServer::SetPassword(const std::string& login, const std::string& password) {
  Impl& m = *impl_;
  if (password.size() < 8) return m.Error("account \"" + login + "\": the password must have at least 8 characters");
  char* verifier = PQencryptPasswordConn(m.conn, password.c_str(), login.c_str(), "scram-sha-256");
  if (verifier == nullptr) return m.Error("account \"" + login + "\": cannot hash the password: " + FirstLine(PQerrorMessage(m.conn)));
  const std::string v = verifier;
  PQfreemem(verifier);
  return m.Exec("setting the password of \"" + login + "\"", "SELECT pliant_set_password($1, $2)", {Text(login), Text(v)});
}

core::Status ClassroomServer::AssignCohort(const std::string& login, const std::string& cohort) {
  return impl_->Exec("assigning cohort \"" + cohort + "\" to \"" + login + "\"", "SELECT pliant_assign_cohort($1, $2)",
                     {Text(login), Text(cohort)});
}

core::Status ClassroomServer::CountFailedSignIn(const std::string& login) {
  return impl_->Exec("counting a refused sign-in", "SELECT pliant_count_failed_sign_in($1)", {Text(login)});
}

core::Status ClassroomServer::Impl::PushScenario(const ScenarioRow& row, bool* inserted) {
  Result r;
  core::Status s = Exec("pushing scenario " + row.name,
                        "INSERT INTO scenarios(hash, name, title, type, content, scene_content) "
                        "VALUES ($1, $2, $3, $4, $5, $6) ON CONFLICT (hash) DO NOTHING",
                        {Text(row.hash), Text(row.name), Text(row.title), Text(row.type), Text(row.content),
                         Text(row.scene_content)},
                        &r);
  if (s.ok() && inserted != nullptr) *inserted = std::atoi(PQcmdTuples(r.get())) > 0;
  return s;
}

core::Status ClassroomServer::PushSession(Database& db, std::int64_t session_id, const PushProgressFn& progress,
                                          PushResult* result, int index, int total) {
  Impl& m = *impl_;
  *result = PushResult();
  SessionRow row;
  core::Status s = db.GetSession(session_id, &row);
  if (!s.ok()) return s;
  const std::string what = "session " + std::to_string(session_id) + " (" + row.uuid + ")";
  if (row.status == SessionStatus::kRecording) return m.Error(what + " is still recording; only finished sessions are pushed");
  if (row.uuid.empty()) return m.Error(what + " has no uuid");
  ScenarioRow scenario;
  s = db.GetScenario(row.scenario_id, &scenario);
  if (!s.ok()) return s;
  TraineeRow trainee;
  bool found = false;
  s = db.FindTrainee(row.trainee, &trainee, &found);
  if (!s.ok()) return s;
  if (!found) return m.Error(what + ": its trainee row is missing in " + db.path());
  std::vector<EventRow> events;
  s = db.ListEvents(session_id, &events);
  if (!s.ok()) return s;
  std::vector<ChunkRow> chunks;
  s = db.ReadChunks(session_id, &chunks);
  if (!s.ok()) return s;
  std::string station_id, server_id;
  s = db.StationId(&station_id);
  if (!s.ok()) return s;
  s = ServerId(&server_id);
  if (!s.ok()) return s;
  result->sha256 = RecordingSha256(chunks);
  std::int64_t recorded_ticks = 0;
  for (const ChunkRow& c : chunks) recorded_ticks += c.ticks;

  // 1. Is it there already (from this or another station)?
  Result r;
  s = m.Exec(what + ": reading its state", "SELECT present, complete, station, chunks, sha256 FROM pliant_session_state($1)",
             {Text(row.uuid)}, &r);
  if (!s.ok()) return s;
  const bool present = PQgetvalue(r.get(), 0, 0)[0] == 't';
  const bool complete = PQgetvalue(r.get(), 0, 1)[0] == 't';
  const std::string owner = PQgetvalue(r.get(), 0, 2);
  if (present && complete) {
    const std::string sha = PQgetvalue(r.get(), 0, 4);
    if (sha != result->sha256)
      return m.Error(what + " is on the server (from " + owner + ") with a different recording (sha256 " + sha +
                     ", here " + result->sha256 + "); not pushed");
    result->already_there = true;
    return db.MarkPushed(session_id, server_id, result->sha256);
  }
  if (m.me.empty()) {
    s = m.Exec(what + ": reading the account", "SELECT session_user", {}, &r);
    if (!s.ok()) return s;
    m.me = PQgetvalue(r.get(), 0, 0);
  }
  const std::string& me = m.me;
  if (present && owner != me)
    return m.Error(what + " is being pushed by station account \"" + owner + "\" (not complete yet); it will finish it");

  // 2. Its trainee, scenario, the station's heartbeat and the session row (not complete yet).
  {
    Impl::Tx tx{&m};
    s = tx.Begin(what);
    if (!s.ok()) return s;
    s = m.Exec(what + ": pushing its trainee", "INSERT INTO trainees(name, cohort) VALUES ($1, $2) ON CONFLICT (name) DO NOTHING",
               {Text(trainee.name), Text(trainee.cohort)});
    if (!s.ok()) return s;
    s = m.PushScenario(scenario, nullptr);
    if (!s.ok()) return s;
    // The station's clock against the server's: a station whose clock is off still sorts right.
    s = m.Exec(what + ": station heartbeat",
               "INSERT INTO stations(id, clock_skew_s) VALUES ($1, extract(epoch FROM now()) - $2::double precision) "
               "ON CONFLICT (id, login) DO UPDATE SET last_seen = now(), clock_skew_s = excluded.clock_skew_s",
               {Text(station_id),
                Real(std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count() +
                     m.clock_offset_s)});
    if (!s.ok()) return s;
    s = m.Exec(what + ": pushing its row",
               "INSERT INTO sessions(uuid, station_id, local_id, trainee, scenario_hash, started, started_server, ended, "
               "status, device, realtime, rate_hz, script, ticks, duration_s, settings, run_json, has_score, total, "
               "breakdown_json, quality_json, trustworthy, chunks, recorded_ticks, recording_sha256, clock_skew_s) "
               "SELECT $1, $2, $3, $4, $5, $6, "
               "  CASE WHEN $6 ~ '^\\d{4}-\\d\\d-\\d\\dT' THEN $6::timestamptz + make_interval(secs => st.clock_skew_s) END, "
               "  $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, $17, $18, $19, $20, $21, $22, $23, $24, st.clock_skew_s "
               "FROM stations st WHERE st.id = $2 AND st.login = current_user ON CONFLICT (uuid) DO NOTHING",
               {Text(row.uuid), Text(station_id), Int(row.id), Text(row.trainee), Text(scenario.hash), Text(row.started),
                Text(row.ended), Text(SessionStatusName(row.status)), Text(row.device), Bool(row.realtime),
                Real(row.rate_hz), Text(row.script), Int(row.ticks), Real(row.duration_s), Text(row.settings_json),
                Text(row.run_json), Bool(row.has_score),
                row.has_score ? Real(row.total) : Param{"", false, true}, Text(row.breakdown_json),
                Text(row.quality_json), Bool(row.trustworthy), Int(static_cast<std::int64_t>(chunks.size())),
                Int(recorded_ticks), Text(result->sha256)});
    if (!s.ok()) return s;
    // Ours? Another station's row (it won the race to insert it) is not visible to this one.
    s = m.Exec(what + ": checking its row", "SELECT 1 FROM sessions WHERE uuid = $1", {Text(row.uuid)}, &r);
    if (!s.ok()) return s;
    if (PQntuples(r.get()) != 1)
      return m.Error(what + " is being pushed by another station account (not complete yet); it will finish it");
    s = tx.Commit(what);
    if (!s.ok()) return s;
  }

  // 3. The chunks the server lacks (a resumed push starts after the last committed batch).
  s = m.Exec(what + ": reading its stored chunks", "SELECT coalesce(max(chunk) + 1, 0), count(*) FROM chunks WHERE session = $1",
             {Text(row.uuid)}, &r);
  if (!s.ok()) return s;
  std::int64_t next = std::atoll(PQgetvalue(r.get(), 0, 0));
  if (std::atoll(PQgetvalue(r.get(), 0, 1)) != next) next = 0;  // not contiguous: send all (ON CONFLICT skips)
  if (!m.chunk_prepared) {
    Result pr(PQprepare(m.conn, "pliant_chunk",
                        "INSERT INTO chunks(session, chunk, first_tick, ticks, data) VALUES ($1, $2, $3, $4, $5) "
                        "ON CONFLICT (session, chunk) DO NOTHING",
                        5, nullptr));
    if (!Ok(pr)) return m.Failed(what + ": preparing the chunk insert", pr.get());
    m.chunk_prepared = true;
  }
  PushProgress p;
  p.session_index = index;
  p.sessions_total = total;
  p.session_id = session_id;
  p.uuid = row.uuid;
  p.chunks_total = static_cast<std::int64_t>(chunks.size());
  p.chunks_done = next;
  if (progress) progress(p);
  for (std::size_t begin = static_cast<std::size_t>(next); begin < chunks.size(); begin += kChunksPerTransaction) {
    const std::size_t end = std::min(chunks.size(), begin + kChunksPerTransaction);
    Impl::Tx tx{&m};
    s = tx.Begin(what + ": chunks");
    if (!s.ok()) return s;
    for (std::size_t i = begin; i < end; ++i) {
      const ChunkRow& c = chunks[i];
      const std::string chunk = std::to_string(c.chunk), first = std::to_string(c.first_tick),
                        ticks = std::to_string(c.ticks);
      const char* values[5] = {row.uuid.c_str(), chunk.c_str(), first.c_str(), ticks.c_str(),
                               reinterpret_cast<const char*>(c.data.data())};
      const int lengths[5] = {0, 0, 0, 0, static_cast<int>(c.data.size())};
      const int formats[5] = {0, 0, 0, 0, 1};
      Result cr(PQexecPrepared(m.conn, "pliant_chunk", 5, values, lengths, formats, 0));
      if (!Ok(cr)) return m.Failed(what + ": pushing chunk " + chunk, cr.get());
      result->bytes_sent += static_cast<std::int64_t>(c.data.size());
    }
    s = tx.Commit(what + ": chunks");
    if (!s.ok()) return s;
    result->chunks_sent += static_cast<std::int64_t>(end - begin);
    p.chunks_done = static_cast<std::int64_t>(end);
    if (progress) progress(p);
  }

  // 4. Events, and complete only when the server's copy of the recording has the station's checksum.
  {
    Impl::Tx tx{&m};
    s = tx.Begin(what + ": completing");
    if (!s.ok()) return s;
    for (std::size_t i = 0; i < events.size(); ++i) {
      const EventRow& e = events[i];
      s = m.Exec(what + ": pushing event " + std::to_string(i),
                 "INSERT INTO events(session, idx, kind, time_s, duration_s, value, detail) "
                 "VALUES ($1, $2, $3, $4, $5, $6, $7) ON CONFLICT (session, idx) DO NOTHING",
                 {Text(row.uuid), Int(static_cast<std::int64_t>(i)), Text(e.kind), Real(e.time_s), Real(e.duration_s),
                  Real(e.value), Text(e.detail)});
      if (!s.ok()) return s;
    }
    s = m.Exec(what + ": completing",
               "UPDATE sessions SET complete = true, completed = now() WHERE uuid = $1 AND recording_sha256 = $2 AND "
               "(SELECT encode(sha256(coalesce(string_agg(c.data, ''::bytea ORDER BY c.chunk), ''::bytea)), 'hex') "
               " FROM chunks c WHERE c.session = $1) = $2 AND "
               "(SELECT count(*) FROM chunks c WHERE c.session = $1) = $3",
               {Text(row.uuid), Text(result->sha256), Int(static_cast<std::int64_t>(chunks.size()))}, &r);
    if (!s.ok()) return s;
    if (std::atoi(PQcmdTuples(r.get())) != 1) {
      return m.Error(what + ": the server's copy of the recording does not match this station's (sha256 " +
                     result->sha256 + ", " + std::to_string(chunks.size()) + " chunks); left incomplete");
    }
    s = tx.Commit(what + ": completing");
    if (!s.ok()) return s;
  }
  return db.MarkPushed(session_id, server_id, result->sha256);
}

namespace {

// Writes a pulled file (through a temporary one: the app never lists half a file), its folder
// made first.
core::Status WritePulledFile(const std::filesystem::path& path, const std::string& text) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  return core::WriteUserFileAtomic(path.string(), text);
}

// The newest server version of each scenario name written into the station's scenario folder.
void WriteScenarioFiles(const std::vector<ScenarioRow>& by_added, const SyncOptions& options, SyncReport* report) {
  namespace fs = std::filesystem;
  std::map<std::string, std::vector<const ScenarioRow*>> versions;
  for (const ScenarioRow& r : by_added) versions[r.name].push_back(&r);
  for (const auto& [name, rows] : versions) {
    if (std::find(options.skip_names.begin(), options.skip_names.end(), name) != options.skip_names.end()) continue;
    if (!IsScenarioName(name)) {
      report->notes.push_back("scenario \"" + name + "\": not written (a file name must match [a-z0-9_-]{1,64})");
      continue;
    }
    const ScenarioRow& newest = *rows.back();
    std::string scene_ref;
    nlohmann::json scene;
    try {
      scene_ref = nlohmann::json::parse(newest.content).at("scene").get<std::string>();
      if (scene_ref.rfind("@scenes/", 0) != 0) scene = nlohmann::json::parse(newest.scene_content);
    } catch (const std::exception&) {
      report->notes.push_back("scenario " + name + ": not written (its stored text has no readable scene)");
      continue;
    }
    // A scene of the station's own: only one whose meshes every station has (shipped, "@...").
    if (scene_ref.rfind("@scenes/", 0) != 0) {
      bool portable = scene_ref == "scenes/" + fs::path(scene_ref).filename().string() && scene.is_object();
      std::string local_mesh;
      if (portable && scene.contains("objects") && scene["objects"].is_array()) {
        for (const auto& o : scene["objects"]) {
          if (o.is_object() && o.contains("mesh") && o["mesh"].is_string() &&
              o["mesh"].get<std::string>().rfind("@", 0) != 0) {
            portable = false;
            local_mesh = o["mesh"].get<std::string>();
          }
        }
      }
      if (!portable) {
        report->notes.push_back("scenario " + name + ": not written (its scene uses meshes of the station that made it" +
                                (local_mesh.empty() ? std::string() : ": " + local_mesh) + "; copy them, or run it from the database)");
        continue;
      }
    }
    const fs::path file = fs::path(options.scenario_dir) / (name + ".json");
    std::error_code ec;
    if (fs::exists(file, ec)) {
      std::string have;
      if (core::Status s = core::ReadUserFile(file.string(), "scenario file", core::kMaxUserJsonBytes, &have); !s.ok()) {
        report->notes.push_back(s.message() + ": kept");
        continue;
      }
      if (have == newest.content) continue;  // up to date
      bool older = false;
      for (const ScenarioRow* r : rows) older = older || r->content == have;
      if (!older) {
        report->notes.push_back(file.string() + ": kept (it differs from every version on the server: a local edit; "
                                "it reaches the server when a session runs it or at the next sync)");
        continue;
      }
    }
    if (scene_ref.rfind("@scenes/", 0) != 0) {
      if (core::Status s = WritePulledFile(fs::path(options.scenario_dir) / scene_ref, newest.scene_content); !s.ok()) {
        report->notes.push_back("scenario " + name + ": " + s.message());
        continue;
      }
    }
    if (core::Status s = WritePulledFile(file, newest.content); !s.ok()) {
      report->notes.push_back("scenario " + name + ": " + s.message());
      continue;
    }
    ++report->scenario_files_written;
  }
}

}  // namespace

core::Status ClassroomServer::Sync(Database& db, const PushProgressFn& progress, SyncReport* report,
                                   const SyncOptions& options) {
  Impl& m = *impl_;
  *report = SyncReport();
  const auto t0 = std::chrono::steady_clock::now();
  std::string server_id;
  core::Status s = ServerId(&server_id);
  if (!s.ok()) return s;
  // Scenarios first (an instructor's edit reaches the server even before a session uses it).
  std::vector<ScenarioRow> scenarios;
  s = db.ListScenarios(&scenarios);
  if (!s.ok()) return s;
  for (const ScenarioRow& sc : scenarios) {
    bool inserted = false;
    s = m.PushScenario(sc, &inserted);
    if (!s.ok()) return s;
    if (inserted) ++report->scenarios_pushed;
  }
  std::vector<std::int64_t> ids;
  s = db.ListUnpushed(server_id, &ids);
  if (!s.ok()) return s;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    PushResult r;
    s = PushSession(db, ids[i], progress, &r, static_cast<int>(i), static_cast<int>(ids.size()));
    if (!s.ok()) {
      // A lost connection ends the sync (the rest resumes next time); a refused session does not.
      if (PQstatus(m.conn) != CONNECTION_OK) return s;
      ++report->sessions_failed;
      report->errors.push_back(s.message());
      continue;
    }
    if (r.already_there) ++report->sessions_already_there;
    else ++report->sessions_pushed;
    report->chunks_sent += r.chunks_sent;
    report->bytes_sent += r.bytes_sent;
  }
  // Pull: the cohort's trainees and the scenarios this station lacks.
  Result r;
  s = m.Exec("pulling trainees", "SELECT name, cohort FROM trainees ORDER BY name", {}, &r);
  if (!s.ok()) return s;
  std::vector<TraineeRow> local;
  s = db.ListTrainees(&local);
  if (!s.ok()) return s;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    const std::string name = PQgetvalue(r.get(), i, 0), cohort = PQgetvalue(r.get(), i, 1);
    bool known = false;
    for (const TraineeRow& t : local) known = known || (t.name == name && t.cohort == cohort);
    if (known) continue;
    TraineeRow added;
    s = db.FindOrAddTrainee(name, cohort, &added);
    if (!s.ok()) {
      report->errors.push_back("trainee \"" + name + "\": " + s.message());
      continue;
    }
    ++report->trainees_pulled;
  }
  s = m.Exec("pulling scenarios", "SELECT hash, name, title, type, content, scene_content FROM scenarios ORDER BY added, hash",
             {}, &r);
  if (!s.ok()) return s;
  std::vector<ScenarioRow> on_server;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    ScenarioRow row;
    row.hash = PQgetvalue(r.get(), i, 0);
    row.name = PQgetvalue(r.get(), i, 1);
    row.title = PQgetvalue(r.get(), i, 2);
    row.type = PQgetvalue(r.get(), i, 3);
    row.content = PQgetvalue(r.get(), i, 4);
    row.scene_content = PQgetvalue(r.get(), i, 5);
    row.source = "server " + server_id;
    on_server.push_back(row);
    bool known = false;
    for (const ScenarioRow& sc : scenarios) known = known || sc.hash == row.hash;
    if (known) continue;
    std::int64_t id = 0;
    s = db.UpsertScenario(row, &id);
    if (!s.ok()) return s;
    ++report->scenarios_pulled;
  }
  if (!options.scenario_dir.empty()) WriteScenarioFiles(on_server, options, report);
  report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return core::Status::Ok();
}

namespace {

constexpr const char* kSessionColumns =
    "SELECT s.uuid, s.trainee, coalesce(c.name, ''), s.scenario_hash, s.started, s.ended, s.status, s.device, "
    "s.realtime, s.rate_hz, s.script, s.ticks, s.duration_s, s.recorded_ticks, s.chunks, s.has_score, "
    "coalesce(s.total, 0), s.trustworthy, s.breakdown_json, s.quality_json, s.run_json, s.settings, s.station "
    "FROM sessions s LEFT JOIN scenarios c ON c.hash = s.scenario_hash ";

core::Status ReadSessionRows(const PGresult* r, std::vector<SessionRow>* out) {
  for (int i = 0; i < PQntuples(r); ++i) {
    SessionRow row;
    auto text = [&](int col) { return std::string(PQgetvalue(r, i, col)); };
    row.uuid = text(0);
    row.trainee = text(1);
    row.scenario = text(2);
    row.scenario_hash = text(3);
    row.started = text(4);
    row.ended = text(5);
    if (!ParseSessionStatus(text(6), &row.status)) return core::Status::Error("session " + row.uuid + ": bad status");
    row.device = text(7);
    row.realtime = text(8) == "t";
    row.rate_hz = std::strtod(PQgetvalue(r, i, 9), nullptr);
    row.script = text(10);
    row.ticks = std::atoll(PQgetvalue(r, i, 11));
    row.duration_s = std::strtod(PQgetvalue(r, i, 12), nullptr);
    row.recorded_ticks = std::atoll(PQgetvalue(r, i, 13));
    row.chunks = std::atoll(PQgetvalue(r, i, 14));
    row.has_score = text(15) == "t";
    row.total = std::strtod(PQgetvalue(r, i, 16), nullptr);
    row.trustworthy = text(17) == "t";
    row.breakdown_json = text(18);
    row.quality_json = text(19);
    row.run_json = text(20);
    row.settings_json = text(21);
    row.station = text(22);
    out->push_back(std::move(row));
  }
  return core::Status::Ok();
}

}  // namespace

core::Status ClassroomServer::ListTrainees(std::vector<TraineeRow>* out) {
  out->clear();
  Result r;
  core::Status s = impl_->Exec("listing trainees",
                               "SELECT name, cohort, to_char(created AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"') "
                               "FROM trainees ORDER BY name",
                               {}, &r);
  if (!s.ok()) return s;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    TraineeRow t;
    t.name = PQgetvalue(r.get(), i, 0);
    t.cohort = PQgetvalue(r.get(), i, 1);
    t.created = PQgetvalue(r.get(), i, 2);
    out->push_back(std::move(t));
  }
  return core::Status::Ok();
}

core::Status ClassroomServer::ListSessions(const SessionFilter& filter, const std::string& cohort,
                                           std::vector<SessionRow>* out) {
  out->clear();
  Result r;
  core::Status s = impl_->Exec(
      "listing sessions",
      std::string(kSessionColumns) +
          "LEFT JOIN trainees t ON t.name = s.trainee WHERE s.complete AND ($1 = '' OR s.trainee = $1) AND "
          "($2 = '' OR c.name = $2) AND ($3 = '' OR s.started >= $3) AND ($4 = '' OR s.started < $4) AND "
          "($5 = '' OR t.cohort = $5) ORDER BY s.started_server, s.started, s.uuid",
      {Text(filter.trainee), Text(filter.scenario), Text(filter.since), Text(filter.until), Text(cohort)}, &r);
  if (!s.ok()) return s;
  return ReadSessionRows(r.get(), out);
}

core::Status ClassroomServer::GetSession(const std::string& uuid, SessionRow* out, ScenarioRow* scenario) {
  Impl& m = *impl_;
  // A whole UUID, or a prefix of at least 8 hex digits that only one readable session has.
  bool hex_prefix = uuid.size() >= 8 && uuid.size() <= 36;
  for (char c : uuid) hex_prefix = hex_prefix && (std::isxdigit(static_cast<unsigned char>(c)) || c == '-');
  if (!hex_prefix) return m.Error("\"" + uuid + "\" is not a session UUID (or a prefix of 8 or more of its hex digits)");
  Result r;
  core::Status s = m.Exec("reading session " + uuid,
                          std::string(kSessionColumns) + "WHERE s.complete AND s.uuid::text LIKE $1 || '%' LIMIT 2",
                          {Text(uuid)}, &r);
  if (!s.ok()) return s;
  if (PQntuples(r.get()) == 0) return m.Error("no session " + uuid + " (or not one this account may read)");
  if (PQntuples(r.get()) > 1) return m.Error("session prefix " + uuid + " is not unique: give more digits");
  std::vector<SessionRow> rows;
  s = ReadSessionRows(r.get(), &rows);
  if (!s.ok()) return s;
  *out = std::move(rows[0]);
  if (scenario != nullptr) {
    s = m.Exec("reading the scenario of session " + out->uuid,
               "SELECT hash, name, title, type, content, scene_content FROM scenarios WHERE hash = $1",
               {Text(out->scenario_hash)}, &r);
    if (!s.ok()) return s;
    if (PQntuples(r.get()) != 1) return m.Error("session " + out->uuid + ": its scenario " + out->scenario_hash + " is missing");
    *scenario = ScenarioRow();
    scenario->hash = PQgetvalue(r.get(), 0, 0);
    scenario->name = PQgetvalue(r.get(), 0, 1);
    scenario->title = PQgetvalue(r.get(), 0, 2);
    scenario->type = PQgetvalue(r.get(), 0, 3);
    scenario->content = PQgetvalue(r.get(), 0, 4);
    scenario->scene_content = PQgetvalue(r.get(), 0, 5);
    scenario->source = "server " + describe();
  }
  return core::Status::Ok();
}

core::Status ClassroomServer::LearningCurve(const std::string& trainee, const std::string& scenario,
                                            std::vector<LearningPoint>* out) {
  out->clear();
  Result r;
  core::Status s = impl_->Exec("reading the learning curve",
                               "SELECT s.uuid, s.started, s.total, s.trustworthy FROM sessions s "
                               "JOIN scenarios c ON c.hash = s.scenario_hash WHERE s.complete AND s.has_score AND "
                               "s.trainee = $1 AND c.name = $2 ORDER BY s.started_server, s.started, s.uuid",
                               {Text(trainee), Text(scenario)}, &r);
  if (!s.ok()) return s;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    LearningPoint p;
    p.uuid = PQgetvalue(r.get(), i, 0);
    p.started = PQgetvalue(r.get(), i, 1);
    p.total = std::strtod(PQgetvalue(r.get(), i, 2), nullptr);
    p.trustworthy = PQgetvalue(r.get(), i, 3)[0] == 't';
    out->push_back(std::move(p));
  }
  return core::Status::Ok();
}

core::Status ClassroomServer::ListEvents(const std::string& uuid, std::vector<EventRow>* out) {
  out->clear();
  Result r;
  core::Status s = impl_->Exec("reading the events of session " + uuid,
                               "SELECT kind, time_s, duration_s, value, detail FROM events WHERE session = $1::uuid "
                               "ORDER BY idx",
                               {Text(uuid)}, &r);
  if (!s.ok()) return s;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    out->push_back({PQgetvalue(r.get(), i, 0), std::strtod(PQgetvalue(r.get(), i, 1), nullptr),
                    std::strtod(PQgetvalue(r.get(), i, 2), nullptr), std::strtod(PQgetvalue(r.get(), i, 3), nullptr),
                    PQgetvalue(r.get(), i, 4)});
  }
  return core::Status::Ok();
}

core::Status ClassroomServer::ReadRecording(const std::string& uuid, std::vector<haptics::ServoSample>* out) {
  Impl& m = *impl_;
  out->clear();
  // Binary results: the bytea comes back as its bytes, not hex text.
  const char* values[1] = {uuid.c_str()};
  Result r(PQexecParams(m.conn, "SELECT chunk, first_tick, ticks, data FROM chunks WHERE session = $1::uuid ORDER BY chunk",
                        1, nullptr, values, nullptr, nullptr, 1));
  if (!Ok(r)) return m.Failed("reading the recording of session " + uuid, r.get());
  auto be = [](const char* p, int bytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<unsigned char>(p[i]);
    return v;
  };
  std::vector<ChunkRow> chunks(static_cast<std::size_t>(PQntuples(r.get())));
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    // int4, int8, int4 in network byte order.
    if (PQgetlength(r.get(), i, 0) != 4 || PQgetlength(r.get(), i, 1) != 8 || PQgetlength(r.get(), i, 2) != 4)
      return m.Error("session " + uuid + ": unexpected chunk row shape");
    ChunkRow& c = chunks[static_cast<std::size_t>(i)];
    c.chunk = static_cast<std::int32_t>(be(PQgetvalue(r.get(), i, 0), 4));
    c.first_tick = static_cast<std::int64_t>(be(PQgetvalue(r.get(), i, 1), 8));
    c.ticks = static_cast<std::int32_t>(be(PQgetvalue(r.get(), i, 2), 4));
    const char* data = PQgetvalue(r.get(), i, 3);
    c.data.assign(reinterpret_cast<const std::uint8_t*>(data),
                  reinterpret_cast<const std::uint8_t*>(data) + PQgetlength(r.get(), i, 3));
  }
  // The copy must be the one the station checked in when it completed the push.
  Result sr;
  core::Status s = m.Exec("reading the checksum of session " + uuid,
                          "SELECT recording_sha256 FROM sessions WHERE uuid = $1::uuid AND complete", {Text(uuid)}, &sr);
  if (!s.ok()) return s;
  if (PQntuples(sr.get()) != 1) return m.Error("no session " + uuid + " (or not one this account may read)");
  const std::string want = PQgetvalue(sr.get(), 0, 0), have = RecordingSha256(chunks);
  if (want != have)
    return m.Error("session " + uuid + ": the recording's sha256 is " + have + ", the session row says " + want);
  return DecodeRecording(chunks, "server " + describe() + ": session " + uuid, out);
}

}  // namespace pliant::curriculum

// gettext for the training app's strings: domain "pliant" bound to the compiled catalogs
// (build/locale/LANG/LC_MESSAGES/pliant.mo, or the installed share/locale). The language switches
// at run time through LANGUAGE and a fresh textdomain() call (which makes glibc drop its cache of
// translations). LANGUAGE is ignored under the plain "C" locale, so a process that starts without a
// usable locale falls back to C.UTF-8 for LC_CTYPE / LC_MESSAGES only: LC_NUMERIC stays "C", and
// numbers in files go through std::to_chars anyway (number_text.h).
#include "i18n.h"

#include <libintl.h>

#include <clocale>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

namespace pliant::app::gui {
namespace {

constexpr const char* kDomain = "pliant";

std::string& LanguageRef() {
  static std::string language = "en";
  return language;
}

// True when `locale` (a setlocale result) is the plain C / POSIX locale, under which glibc
// ignores LANGUAGE.
bool IsPlainC(const char* locale) {
  return locale == nullptr || std::strcmp(locale, "C") == 0 || std::strcmp(locale, "POSIX") == 0;
}

// A folder holding at least one compiled catalog of the domain.
bool HasCatalog(const std::filesystem::path& dir) {
  std::error_code ec;
  for (const Language& l : Languages()) {
    if (std::filesystem::exists(dir / l.code / "LC_MESSAGES" / (std::string(kDomain) + ".mo"), ec)) return true;
  }
  return false;
}

}  // namespace

const std::vector<Language>& Languages() {
  static const std::vector<Language> k = {
      {"en", "English"}, {"de", "Deutsch"}, {"es", "Español"}, {"fr", "Français"}, {"zh_CN", "简体中文"}};
  return k;
}

bool InitI18n(const std::string& locale_dir, std::string* error) {
  // 1. A locale under which LANGUAGE works: the environment's, else C.UTF-8. Messages and
  //    character classes only; numbers stay in the C locale.
  const char* messages = std::setlocale(LC_MESSAGES, "");
  if (IsPlainC(messages)) messages = std::setlocale(LC_MESSAGES, "C.UTF-8");
  const char* ctype = std::setlocale(LC_CTYPE, "");
  if (IsPlainC(ctype)) std::setlocale(LC_CTYPE, "C.UTF-8");
  std::setlocale(LC_NUMERIC, "C");

  // 2. The catalogs: the given folder, else the installed one.
  std::filesystem::path dir = locale_dir;
  if (dir.empty() || !HasCatalog(dir)) {
    const std::filesystem::path installed = "/usr/share/locale";
    const std::filesystem::path local = "/usr/local/share/locale";
    if (HasCatalog(local)) dir = local;
    else if (HasCatalog(installed)) dir = installed;
  }
  bool ok = true;
  if (!HasCatalog(dir)) {
    ok = false;
    if (error != nullptr) {
      *error = "no compiled catalogs (LANG/LC_MESSAGES/" + std::string(kDomain) + ".mo) in \"" +
               (locale_dir.empty() ? std::string("(default)") : locale_dir) +
               "\": the UI shows English (build the pliant_locale target, or set PLIANT_LOCALE_DIR)";
    }
  }
  if (IsPlainC(messages) && error != nullptr && ok) {
    ok = false;
    *error = "neither the environment's locale nor C.UTF-8 is available: the UI shows English";
  }
  if (!dir.empty()) bindtextdomain(kDomain, dir.string().c_str());
  bind_textdomain_codeset(kDomain, "UTF-8");
  textdomain(kDomain);
  SetLanguage(LanguageRef());
  return ok;
}

void SetLanguage(const std::string& code) {
  std::string chosen = "en";
  for (const Language& l : Languages()) {
    if (code == l.code) chosen = code;
  }
  LanguageRef() = chosen;
  // LANGUAGE takes precedence over LC_MESSAGES in glibc's lookup; "en" has no catalog, so the
  // msgids show. textdomain() again invalidates glibc's cached translations.
  setenv("LANGUAGE", chosen.c_str(), 1);
  textdomain(kDomain);
}

const std::string& CurrentLanguage() { return LanguageRef(); }

const char* Translate(const char* msgid) {
  if (msgid == nullptr || *msgid == 0) return "";  // gettext("") would return the header
  if (LanguageRef() == "en") return msgid;
  return dgettext(kDomain, msgid);
}

}  // namespace pliant::app::gui

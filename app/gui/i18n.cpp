// Placeholder: gettext (replaced by its implementation).
#include "i18n.h"

namespace pliant::app::gui {
namespace {
std::string g_language = "en";
}
const std::vector<Language>& Languages() {
  static const std::vector<Language> k = {
      {"en", "English"}, {"de", "Deutsch"}, {"es", "Español"}, {"fr", "Français"}, {"zh_CN", "简体中文"}};
  return k;
}
bool InitI18n(const std::string&, std::string*) { return true; }
void SetLanguage(const std::string& code) { g_language = code; }
const std::string& CurrentLanguage() { return g_language; }
const char* Translate(const char* msgid) { return msgid; }
}  // namespace pliant::app::gui

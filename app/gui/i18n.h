#pragma once
/// \file i18n.h
/// User-facing strings through gettext (domain "pliant", catalogs compiled from i18n/*.po by
/// msgfmt at build time into build/locale/LANG/LC_MESSAGES/pliant.mo). Mark a string with _("...")
/// where it is shown and with N_("...") where it is only stored (then show it through _(s)).
/// The language switches at run time (SetLanguage); numbers in files never go through the UI
/// locale (number_text.h).
#include <string>
#include <vector>

namespace pliant::app::gui {

struct Language {
  const char* code;         ///< "en", "de", "es", "fr", "zh_CN".
  const char* native_name;  ///< "English", "Deutsch", "Español", "Français", "简体中文".
};

/// The languages the app ships, English first.
const std::vector<Language>& Languages();

/// Binds the text domain to `locale_dir` (empty: the build's or the installed locale folder)
/// and sets the C.UTF-8 fallback locale. Returns false with `*error` when no catalog is found.
bool InitI18n(const std::string& locale_dir, std::string* error);
/// Switches the UI language ("en", "de", ...; unknown codes fall back to English). Takes effect
/// for the next string translated.
void SetLanguage(const std::string& code);
const std::string& CurrentLanguage();

/// The translation of `msgid` in the current language (msgid itself for English or when missing).
const char* Translate(const char* msgid);

}  // namespace pliant::app::gui

#define _(s) ::pliant::app::gui::Translate(s)
#define N_(s) (s)

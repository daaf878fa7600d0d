# The translation catalogs: i18n/LANG.po compiled by msgfmt into build/locale/LANG/LC_MESSAGES/pliant.mo
# (the folder the app binds its text domain to; PLIANT_LOCALE_DIR overrides it).
find_package(Gettext REQUIRED)
set(PLIANT_LANGUAGES de es fr zh_CN)
set(pliant_mo_files)
foreach(lang IN LISTS PLIANT_LANGUAGES)
  set(po ${CMAKE_CURRENT_SOURCE_DIR}/${lang}.po)
  set(mo ${PROJECT_BINARY_DIR}/locale/${lang}/LC_MESSAGES/pliant.mo)
  add_custom_command(OUTPUT ${mo}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/locale/${lang}/LC_MESSAGES
    COMMAND ${GETTEXT_MSGFMT_EXECUTABLE} --check --output-file=${mo} ${po}
    DEPENDS ${po}
    COMMENT "msgfmt ${lang}.po"
    VERBATIM)
  list(APPEND pliant_mo_files ${mo})
endforeach()
add_custom_target(pliant_locale ALL DEPENDS ${pliant_mo_files})

#pragma once
/// \file json_nesting.h
/// The nesting limit of the JSON a user gives Pliant (rod configs, scenes, scenarios, stylus and
/// UI scripts, scene sidecars) and of JSON read back from a database.
///
/// Design note. nlohmann's parser is iterative and its destructor too, but its dump() and every
/// validator that walks a value recurse once per level: a rod config or a scenario holding 37,500
/// nested objects (or 100,000 nested arrays) as one value overflowed the stack while that value
/// was printed into the error message (issue 14, SIGSEGV). Each parse of such text therefore
/// scans the nesting first and refuses the file, naming the line where the limit is passed,
/// before the library builds anything: no deeper value exists anywhere in the program, so no
/// later walk or print can recurse past it. The shipped formats nest at most 6 levels (counted
/// over the 33 shipped and generated JSON files; the deepest is the vessel_navigation scene);
/// 64 leaves room for any file a person or a tool writes.
/// Rejected alternative: counting the depth in nlohmann's parser callback. It sees the depth,
/// but not the byte offset for the message, and the sites that parse without a callback
/// (scene sidecars, stored JSON) would all need one.

#include <string>
#include <string_view>

namespace pliant::core {

/// The deepest nesting of arrays and objects a Pliant JSON text may hold.
constexpr int kMaxJsonNesting = 64;

/// Byte offset of the first '[' or '{' outside a string that opens level max_nesting + 1 of
/// `text`, or -1 when every value stays within max_nesting levels (or the text is not JSON at
/// all: the parser then reports that). Strings and their escapes are skipped, so brackets inside
/// them do not count. Linear in the text; allocates nothing.
long long JsonNestingExceeded(std::string_view text, int max_nesting = kMaxJsonNesting);

/// The rule for messages: "nests arrays and objects more than 64 levels deep".
std::string JsonNestingRule(int max_nesting = kMaxJsonNesting);

}  // namespace pliant::core

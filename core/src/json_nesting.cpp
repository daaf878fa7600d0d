#include "pliant/core/json_nesting.h"

namespace pliant::core {

long long JsonNestingExceeded(std::string_view text, int max_nesting) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    switch (c) {
      case '"': in_string = true; break;
      case '[':
      case '{':
        if (++depth > max_nesting) return static_cast<long long>(i);
        break;
      case ']':
      case '}':
        if (depth > 0) --depth;
        break;
      default: break;
    }
  }
  return -1;
}

std::string JsonNestingRule(int max_nesting) {
  return "nests arrays and objects more than " + std::to_string(max_nesting) + " levels deep";
}

}  // namespace pliant::core

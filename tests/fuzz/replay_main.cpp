// pliant_fuzz_replay [--accepts N] TARGET PATH...: runs TARGET on every file named (directories: every regular
// file in them, sorted, not recursive) and reports how many it ran. ctest runs it over each
// target's seed and regression corpora, so the normal build catches a regression without clang.
// Exit 0 when every input ran (a broken invariant aborts) and, with --accepts, exactly N of them
// were accepted by the product; 1 on another count; 2 on a usage error or a missing path.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_target.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  long expect_accepted = -1;
  if (argc >= 3 && std::string(argv[1]) == "--accepts") {
    expect_accepted = std::strtol(argv[2], nullptr, 10);
    argv += 2;
    argc -= 2;
  }
  if (argc < 3) {
    std::fprintf(stderr, "usage: pliant_fuzz_replay [--accepts N] TARGET PATH...\ntargets: %s\n",
                 pliant::fuzz::Names().c_str());
    return 2;
  }
  const pliant::fuzz::TargetFn target = pliant::fuzz::Find(argv[1]);
  if (target == nullptr) {
    std::fprintf(stderr, "pliant_fuzz_replay: no target \"%s\" (targets: %s)\n", argv[1],
                 pliant::fuzz::Names().c_str());
    return 2;
  }
  std::vector<fs::path> inputs;
  for (int i = 2; i < argc; ++i) {
    const fs::path p = argv[i];
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> files;
      for (const fs::directory_entry& e : fs::directory_iterator(p, ec)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
      std::sort(files.begin(), files.end());
      inputs.insert(inputs.end(), files.begin(), files.end());
    } else if (fs::is_regular_file(p, ec)) {
      inputs.push_back(p);
    } else {
      std::fprintf(stderr, "pliant_fuzz_replay: %s: no such file or directory\n", argv[i]);
      return 2;
    }
  }
  for (const fs::path& p : inputs) {
    std::ifstream f(p, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    std::fprintf(stderr, "%s\n", p.c_str());
    target(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("%s: %zu inputs ran, %ld accepted\n", argv[1], inputs.size(),
              pliant::fuzz::Accepted());
  if (inputs.empty()) return 2;
  if (expect_accepted >= 0 && pliant::fuzz::Accepted() != expect_accepted) {
    std::fprintf(stderr, "%s: expected %ld of the inputs accepted, %ld were\n", argv[1],
                 expect_accepted, pliant::fuzz::Accepted());
    return 1;
  }
  return 0;
}

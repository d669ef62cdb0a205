// Every fuzz seed (fuzz/corpus/<format>/) and every stored regression input
// (tests/io/corpus/<format>/) goes through its reader: it must parse or throw
// InvalidInput, nothing else.
#include <gtest/gtest.h>

#include <filesystem>

#include "headforge/core/build_paths.h"
#include "headforge/core/errors.h"
#include "headforge/io/file_util.h"
#include "headforge/io/obj.h"
#include "headforge/io/off.h"
#include "headforge/io/ply.h"
#include "headforge/io/xyz.h"

using namespace headforge;
namespace fs = std::filesystem;

namespace {

int run_dir(const fs::path& dir, const std::function<void(const std::string&, const std::string&)>& parse) {
  int n = 0;
  if (!fs::is_directory(dir)) return 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string data = io::read_file_bytes(e.path());
    SCOPED_TRACE(e.path().string());
    try {
      parse(data, e.path().filename().string());
    } catch (const InvalidInput&) {
    }
    ++n;
  }
  return n;
}

void run_format(const std::string& format, const std::function<void(const std::string&, const std::string&)>& parse) {
  const fs::path root = headforge::core::source_dir();
  const int seeds = run_dir(root / "fuzz" / "corpus" / format, parse);
  run_dir(root / "tests" / "io" / "corpus" / format, parse);
  EXPECT_GT(seeds, 0) << "no seeds for " << format;
}

}  // namespace

TEST(FuzzCorpus, Ply) {
  run_format("ply", [](const std::string& d, const std::string& n) { io::format_ply(io::parse_ply(d, n)); });
}
TEST(FuzzCorpus, Obj) {
  run_format("obj", [](const std::string& d, const std::string& n) {
    io::parse_mtl(d);
    io::format_obj(io::parse_obj(d, n).mesh, "x.mtl");
  });
}
TEST(FuzzCorpus, Off) {
  run_format("off", [](const std::string& d, const std::string& n) { io::format_off(io::parse_off(d, n)); });
}
TEST(FuzzCorpus, Xyz) {
  run_format("xyz", [](const std::string& d, const std::string& n) { io::format_xyz(io::parse_xyz(d, n)); });
}

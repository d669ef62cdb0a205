#include "headforge/core/build_paths.h"

#include <cstdlib>

namespace headforge::core {

std::filesystem::path source_dir() { return std::filesystem::path(HEADFORGE_SOURCE_DIR); }

std::filesystem::path shared_data_dir() {
  if (const char* env = std::getenv("HEADFORGE_DATA"); env && *env) return std::filesystem::path(env);
  return (source_dir() / ".." / "shared" / "data").lexically_normal();
}

}  // namespace headforge::core

#pragma once
// Where the library finds the files that ship beside it: the committed assets
// of the source tree it was built from, and the shared data folder next to
// that tree. The absolute paths are compiled into build_paths.cpp alone, so no
// other object file depends on where the tree was checked out.
#include <filesystem>

namespace headforge::core {

/// The source tree this library was built from (holds assets/).
std::filesystem::path source_dir();

/// The shared data folder: $HEADFORGE_DATA when set and non-empty, else
/// `source_dir()/../shared/data` (lexically normalised). The folder may not exist.
std::filesystem::path shared_data_dir();

}  // namespace headforge::core

#pragma once
// The hierarchy build's per-level detail statistics as JSON, for the
// metrics files of `fit` and `hierarchy`.
#include <nlohmann/json.hpp>

#include <vector>

#include "headforge/subdiv/hierarchy.h"

namespace headforge::cli {

/// One object per level (index 0: the control level; skipped unless
/// `with_level0`): details, measured, the filters' counts and |d|.
inline nlohmann::json detail_levels_json(const std::vector<subdiv::LevelDetailStats>& stats, bool with_level0) {
  nlohmann::json levels = nlohmann::json::array();
  for (size_t i = 0; i < stats.size(); ++i) {
    if (i == 0 && !with_level0) continue;
    const subdiv::LevelDetailStats& st = stats[i];
    levels.push_back({{"level", i},
                      {"details", st.vertices},
                      {"measured", st.measured},
                      {"rejected_too_long", st.rejected},
                      {"despiked", st.despiked},
                      {"isolated", st.isolated},
                      {"unfolded", st.unfolded},
                      {"folded_after", st.folded_after},
                      {"mean_abs", st.mean_abs},
                      {"max_abs", st.max_abs}});
  }
  return levels;
}

}  // namespace headforge::cli

#pragma once
// Command-line parsing shared by the quality reports (fit_quality,
// detect_quality).
#include <cstdlib>
#include <iostream>
#include <string>

namespace headforge::bench {

/// The value that follows the option argv[i]; advances i past it. Prints
/// "<option> needs a value" and exits with status 1 when the option is the
/// last argument.
inline std::string option_value(int argc, char** argv, int& i) {
  if (i + 1 >= argc) {
    std::cerr << argv[i] << " needs a value\n";
    std::exit(1);
  }
  return argv[++i];
}

}  // namespace headforge::bench

#include "cli/cli_util.h"

#include <cmath>
#include <fstream>

#include "util/error.h"

namespace rs {

std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

double parseNumber(const ArgParser& args, const std::string& name, const std::string& command) {
  const std::string v = args.get(name);
  size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(x)) throw errorf(command, ": --", name, " '", v, "' is not a number");
  return x;
}

}  // namespace rs

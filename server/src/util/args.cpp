#include "util/args.h"

#include <cstdio>
#include <optional>
#include <sstream>

#include "util/error.h"

namespace rs {

ArgParser::ArgParser(std::string command, std::string synopsis, std::string description)
    : command_(std::move(command)), synopsis_(std::move(synopsis)), description_(std::move(description)) {}

void ArgParser::option(const std::string& name, const std::string& metavar, const std::string& help) {
  specs_.push_back({name, metavar, help, true});
}

void ArgParser::flag(const std::string& name, const std::string& help) {
  specs_.push_back({name, "", help, false});
}

void ArgParser::positional(const std::string& name, const std::string& help) {
  positionals_.emplace_back(name, help);
}

bool ArgParser::parse(int argc, char** argv) {
  size_t nextPositional = 0;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(help().c_str(), stdout);
      return false;
    }
    if (arg.rfind("--", 0) == 0) {
      std::string name = arg.substr(2), value;
      const size_t eq = name.find('=');
      const bool inlineValue = eq != std::string::npos;
      if (inlineValue) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      const Spec* spec = nullptr;
      for (const Spec& s : specs_)
        if (s.name == name) spec = &s;
      if (!spec) throw errorf(command_, ": unknown option '--", name, "' (see ", command_, " --help)");
      if (spec->takesValue && !inlineValue) {
        if (i + 1 >= argc) throw errorf(command_, ": option --", name, " needs a value (", spec->metavar, ")");
        value = argv[++i];
      } else if (!spec->takesValue && inlineValue) {
        throw errorf(command_, ": option --", name, " takes no value");
      }
      values_[name] = value;
      continue;
    }
    if (nextPositional >= positionals_.size())
      throw errorf(command_, ": unexpected argument '", arg, "' (see ", command_, " --help)");
    values_[positionals_[nextPositional++].first] = arg;
  }
  if (nextPositional < positionals_.size())
    throw errorf(command_, ": missing ", positionals_[nextPositional].first, " (see ", command_, " --help)");
  return true;
}

std::string ArgParser::get(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second;
}

namespace {

// The whole of text as an integer in lo..hi, or nothing.
std::optional<int64_t> parseInteger(const std::string& text, int64_t lo, int64_t hi) {
  size_t used = 0;
  long long x = 0;
  try {
    x = std::stoll(text, &used);
  } catch (...) {
    return std::nullopt;
  }
  if (used != text.size() || text.empty() || x < lo || x > hi) return std::nullopt;
  return int64_t(x);
}

}  // namespace

int ArgParser::getInt(const std::string& name, int fallback, int lo, int hi) const {
  if (!has(name)) return fallback;
  const std::string v = get(name);
  const auto x = parseInteger(v, lo, hi);
  if (!x) throw errorf(command_, ": --", name, " '", v, "' must be an integer in ", lo, "..", hi);
  return int(*x);
}

std::vector<int64_t> ArgParser::getIntList(const std::string& name, const std::string& fallback, int64_t lo,
                                           int64_t hi) const {
  const std::string text = get(name, fallback);
  std::vector<int64_t> out;
  size_t pos = 0;
  for (;;) {
    const size_t comma = text.find(',', pos);
    const std::string item = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    const auto x = parseInteger(item, lo, hi);
    if (!x) throw errorf(command_, ": --", name, ": '", item, "' must be an integer in ", lo, "..", hi);
    out.push_back(*x);
    if (comma == std::string::npos) return out;
    pos = comma + 1;
  }
}

void ArgParser::getSize(const std::string& name, int& width, int& height) const {
  if (!has(name)) return;
  const std::string v = get(name);
  int w = 0, h = 0;
  char extra = 0;
  if (std::sscanf(v.c_str(), "%dx%d%c", &w, &h, &extra) != 2 || w < 1 || h < 1 || w > 16384 || h > 16384)
    throw errorf(command_, ": --", name, " '", v, "' must be WIDTHxHEIGHT, each 1..16384");
  width = w;
  height = h;
}

std::string ArgParser::help() const {
  std::ostringstream s;
  s << "usage: " << synopsis_ << "\n\n" << description_ << "\n";
  if (!positionals_.empty()) {
    s << "\narguments:\n";
    for (const auto& [name, h] : positionals_) s << "  " << name << "\n      " << h << "\n";
  }
  s << "\noptions:\n";
  for (const Spec& sp : specs_) {
    s << "  --" << sp.name << (sp.takesValue ? " " + sp.metavar : "") << "\n      " << sp.help << "\n";
  }
  s << "  --help\n      show this help\n";
  return s.str();
}

}  // namespace rs

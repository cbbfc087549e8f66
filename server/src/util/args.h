// Command-line options for the `raystream` subcommands, each with --help.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace rs {

class ArgParser {
 public:
  ArgParser(std::string command, std::string synopsis, std::string description);
  // --name VALUE
  void option(const std::string& name, const std::string& metavar, const std::string& help);
  // --name (no value)
  void flag(const std::string& name, const std::string& help);
  void positional(const std::string& name, const std::string& help);

  // False when --help was given (help printed to stdout). Throws rs::Error on unknown
  // options, missing values or missing positionals.
  bool parse(int argc, char** argv);

  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  int getInt(const std::string& name, int fallback, int lo, int hi) const;
  // "A,B,...": integers in lo..hi (the fallback text when the option is absent).
  std::vector<int64_t> getIntList(const std::string& name, const std::string& fallback, int64_t lo,
                                  int64_t hi) const;
  // "WxH"
  void getSize(const std::string& name, int& width, int& height) const;
  std::string help() const;

 private:
  struct Spec {
    std::string name, metavar, help;
    bool takesValue;
  };
  std::string command_, synopsis_, description_;
  std::vector<Spec> specs_;
  std::vector<std::pair<std::string, std::string>> positionals_;
  std::map<std::string, std::string> values_;
};

}  // namespace rs

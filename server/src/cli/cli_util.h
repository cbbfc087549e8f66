// What the subcommands share: the CPU's name for benchmark records, numeric options.
#pragma once

#include <string>

#include "util/args.h"

namespace rs {

// /proc/cpuinfo's model name ("unknown" where there is none).
std::string cpuModel();
// --name's value as a finite number; throws rs::Error "<command>: --name 'x' is not a number".
double parseNumber(const ArgParser& args, const std::string& name, const std::string& command = "raystream bench");

}  // namespace rs

// The `raystream` subcommands. Each returns the process exit code; rs::Error is caught in
// main and printed as "raystream: <message>".
#pragma once

namespace rs {

int runInfo(int argc, char** argv);
int runRender(int argc, char** argv);
int runBench(int argc, char** argv);
int runServe(int argc, char** argv);
int runBenchEncode(int argc, char** argv);
int runModes(int argc, char** argv);
int runAdvect(int argc, char** argv);
int runConvert(int argc, char** argv);

}  // namespace rs

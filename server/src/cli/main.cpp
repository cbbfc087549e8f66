// raystream: the render server's command line (serve, info, render, bench, modes, bench-encode, advect, convert,
// version).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include <memory>

#include <tbb/global_control.h>
#include <tbb/version.h>

#include "cli/commands.h"
#include "data/loaders/vtk_loader.h"
#include "encode/image_io.h"
#include "data/source.h"
#include "net/library_versions.h"
#include "render/kernels/kernel_isa.h"
#include "util/version.h"
#include "util/error.h"

namespace {

const char* kUsage =
    "usage: raystream <command> [options]\n"
    "\n"
    "Remote visualization of huge volumes and tetrahedral meshes, ray cast on the CPU.\n"
    "\n"
    "commands:\n"
    "  serve            the render server (web client, WebSocket sessions, /metrics)\n"
    "  info FILE        dims, spacing, type, value range, fields and memory of a data set\n"
    "  render           render a scene (or a camera path) to image files\n"
    "  bench            the thesis benchmark protocol on a data set and mode (speed and error)\n"
    "  modes            the render modes: data kinds, compositing, default trees, the keys each reads\n"
    "  bench-encode     tile encodings: encode time, bytes per frame and the error they cause\n"
    "  advect           tracers through a grid's vector field (RK4), timed; tracks as CSV\n"
    "  convert          a grid volume from any format into a raw file + JSON sidecar\n"
    "  version          versions of raystream and its libraries, the SIMD paths built and the one used\n"
    "\n"
    "Run 'raystream <command> --help' for the options of a command.\n";

}  // namespace

int main(int argc, char** argv) {
#if defined(__SANITIZE_THREAD__)
  // ThreadSanitizer builds: Debian's oneTBB is not instrumented, so TSan cannot see its task
  // hand-offs and reports every tbb::parallel_for as racing (tests/tsan.supp). With one TBB
  // thread each parallel loop runs on the thread that calls it; the threads we own (the
  // network service thread, the scheduler's workers, sessions) still run concurrently and
  // are what TSan checks.
  const auto serialTbb = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, 1);
#endif
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  try {
    // A bad RAYSTREAM_ISA is reported before any work (render/kernels/kernel_isa.h).
    (void)rs::activeIsa();
    if (command == "info") return rs::runInfo(argc - 2, argv + 2);
    if (command == "render") return rs::runRender(argc - 2, argv + 2);
    if (command == "bench") return rs::runBench(argc - 2, argv + 2);
    if (command == "serve") return rs::runServe(argc - 2, argv + 2);
    if (command == "modes") return rs::runModes(argc - 2, argv + 2);
    if (command == "bench-encode") return rs::runBenchEncode(argc - 2, argv + 2);
    if (command == "advect") return rs::runAdvect(argc - 2, argv + 2);
    if (command == "convert") return rs::runConvert(argc - 2, argv + 2);
    if (command == "version" || command == "--version") {
      std::printf("raystream %s (protocol %d), built for x86-64-v3 (AVX2, FMA), kernels for %s; running %s%s\n",
                  rs::kVersion, rs::kProtocolVersion,
                  rs::isaCompiled(rs::Isa::kAvx512) ? "avx2 and avx512" : "avx2",
                  rs::isaName(rs::activeIsa()), std::getenv("RAYSTREAM_ISA") ? " (RAYSTREAM_ISA)" : "");
      std::printf("VTK %s, OpenImageIO %s, libwebsockets %s, oneTBB %s\n", rs::vtkVersion().c_str(),
                  rs::openImageIoVersion().c_str(), rs::libwebsocketsVersion().c_str(), TBB_VERSION_STRING);
      std::printf("readers: %s\n", rs::readerLibraryVersions().c_str());
      return 0;
    }
    std::fprintf(stderr, "raystream: unknown command '%s'\n\n%s", command.c_str(), kUsage);
    return 2;
  } catch (const rs::Error& e) {
    // Messages that name their command already ("raystream render: --scene is required") keep
    // one prefix.
    const std::string prefix = "raystream " + command + ": ";
    const std::string what = e.what();
    std::fprintf(stderr, "%s%s\n", what.rfind(prefix, 0) == 0 ? "" : prefix.c_str(), what.c_str());
    return 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "raystream %s: out of memory\n", command.c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "raystream %s: internal error: %s\n", command.c_str(), e.what());
    return 3;
  }
}

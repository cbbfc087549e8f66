// raystream advect: tracers through a grid's vector field (data/advection.h), timed, with
// what ended them; the tracks optionally written as CSV.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include "cli/cli_util.h"
#include "cli/commands.h"
#include "accel/tet/tet_vector_field.h"
#include "data/advection.h"
#include "data/source.h"
#include "util/error.h"

namespace rs {

int runAdvect(int argc, char** argv) {
  ArgParser args("raystream advect", "raystream advect --data FILE --vector SPEC [options]",
                 "Tracers advected through a grid's vector field by RK4 (data/advection.h): seeds\n"
                 "spread at random (seeded) in a box, or on a line; the field's components are three\n"
                 "fields (\"vx,vy,vz\") or a VTK vector array (\"v\": its v[0], v[1], v[2]); time steps\n"
                 "of the field are interpolated linearly. Prints the timing and how the tracks ended;\n"
                 "--out writes the tracks as CSV (track, point, x, y, z).");
  args.option("data", "FILE|gen:...", "the grid (any format `raystream info` reads)");
  args.option("vector", "SPEC", "the vector field: a vector array's name, or three field names");
  args.option("seeds", "N", "tracers (default 1000)");
  args.option("seed-box", "X0,Y0,Z0,X1,Y1,Z1", "where the seeds are spread (default: the grid's box)");
  args.option("seed-random", "S", "the seeds' random generator seed (default 1)");
  args.option("steps", "N", "RK4 steps per tracer at most (default 200)");
  args.option("step-cells", "H", "cells the fastest point moves per step (default 0.25)");
  args.option("time", "T", "the field's time step at the seeds (default 0; fractional between steps)");
  args.option("step-time", "S", "field time steps per unit of advection time (default 1)");
  args.option("keep-every", "K", "keep every K-th point of a track (default 1)");
  args.option("threads", "N", "worker threads (default: all cores)");
  args.option("out", "FILE.csv", "write the tracks");
  args.flag("json", "print one JSON object");
  if (!args.parse(argc, argv)) return 0;
  const std::string cmd = "raystream advect";
  if (!args.has("data")) throw Error("raystream advect: --data is required");
  if (!args.has("vector")) throw Error("raystream advect: --vector is required");
  std::unique_ptr<tbb::global_control> threads;
  if (args.has("threads"))
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    size_t(args.getInt("threads", 0, 1, 1024)));
  const DataSet data = openData(args.get("data"));
  if (data.surface)
    throw errorf("raystream advect: '", args.get("data"), "' is a triangle surface (tracers need a grid's or a tet mesh's vector field)");
  std::unique_ptr<VectorField> fieldPtr;
  if (data.volume) fieldPtr = std::make_unique<GridVectorField>(GridVectorField::make(data.volume, args.get("vector")));
  else fieldPtr = TetVectorField::make(data.mesh, args.get("vector"));
  const VectorField& field = *fieldPtr;
  AdvectOptions o;
  o.steps = args.getInt("steps", 200, 0, 100000000);
  o.keepEvery = args.getInt("keep-every", 1, 1, 100000000);
  if (args.has("step-cells")) o.stepCells = parseNumber(args, "step-cells", cmd);
  if (args.has("time")) o.startTime = parseNumber(args, "time", cmd);
  if (args.has("step-time")) o.stepTime = parseNumber(args, "step-time", cmd);
  const int n = args.getInt("seeds", 1000, 1, 100000000);
  Box3d box = field.bounds();
  if (args.has("seed-box")) {
    const std::string v = args.get("seed-box");
    double x[6];
    if (std::sscanf(v.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf", &x[0], &x[1], &x[2], &x[3], &x[4], &x[5]) != 6)
      throw errorf("raystream advect: --seed-box '", v, "' is not X0,Y0,Z0,X1,Y1,Z1");
    box = Box3d{Vec3d(x[0], x[1], x[2]), Vec3d(x[3], x[4], x[5])};
    for (int a = 0; a < 3; ++a)
      if (!(box.lo[a] <= box.hi[a]) || !std::isfinite(box.lo[a]) || !std::isfinite(box.hi[a]))
        throw errorf("raystream advect: --seed-box '", v, "': each min must be finite and <= its max");
  }
  std::mt19937_64 rng(uint64_t(args.getInt("seed-random", 1, 0, 1 << 30)));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3d> seeds(static_cast<size_t>(n));
  for (Vec3d& p : seeds)
    for (int a = 0; a < 3; ++a) p[a] = box.lo[a] + u(rng) * (box.hi[a] - box.lo[a]);

  const auto start = std::chrono::steady_clock::now();
  const std::vector<Track> tracks = advect(field, seeds, o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  uint64_t points = 0, stepsDone = 0;
  nlohmann::json ends = {{"steps", 0}, {"left", 0}, {"not_finite", 0}, {"still", 0}};
  for (const Track& t : tracks) {
    points += t.points.size();
    ends[trackEndName(t.end)] = ends[trackEndName(t.end)].get<int64_t>() + 1;
  }
  // Steps taken: points past the seed, times keep_every (the last point may be a partial k).
  for (const Track& t : tracks) stepsDone += uint64_t(t.points.size() - 1) * uint64_t(o.keepEvery);
  if (args.has("out")) {
    std::ofstream out(args.get("out"));
    if (!out) throw errorf("raystream advect: cannot write '", args.get("out"), "'");
    out << "track,point,x,y,z\n";
    char line[160];
    for (size_t i = 0; i < tracks.size(); ++i)
      for (size_t k = 0; k < tracks[i].points.size(); ++k) {
        const Vec3d& p = tracks[i].points[k];
        std::snprintf(line, sizeof line, "%zu,%zu,%.9g,%.9g,%.9g\n", i, k, p.x, p.y, p.z);
        out << line;
      }
    if (!out) throw errorf("raystream advect: writing '", args.get("out"), "' failed");
  }
  nlohmann::json j = {{"data", data.source()},
                      {"vector", {field.component(0), field.component(1), field.component(2)}},
                      {"time_steps", field.timeSteps()},
                      {"tracers", n},
                      {"steps", o.steps},
                      {"step_cells", o.stepCells},
                      {"dt", advectionStep(field, o)},
                      {"max_speed", field.maxSpeed()},
                      {"min_cell", field.minCell()},
                      {"points", points},
                      {"ends", ends},
                      {"seconds", seconds},
                      {"tracer_steps_per_s", seconds > 0 ? double(stepsDone) / seconds : 0.0},
                      {"integrator", "rk4"},
                      {"threads", tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)},
                      {"cpu", cpuModel()}};
  if (args.has("json")) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("%d tracers x %d steps (RK4, dt %.4g: %.3g cells per step at the field's max speed %.4g)\n", n, o.steps,
                advectionStep(field, o), o.stepCells, field.maxSpeed());
    std::printf("%.3f s, %.3g tracer steps/s; ended: %s\n", seconds, j["tracer_steps_per_s"].get<double>(),
                ends.dump().c_str());
  }
  return 0;
}

}  // namespace rs

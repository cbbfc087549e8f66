// What the VTK-based loaders share (vtk_loader.cpp, surface_loader.cpp): VTK's messages
// captured per thread and turned into rs::Error, and the memory budget check.
#pragma once

#include <cstdint>
#include <new>
#include <string>
#include <vector>

#include "data/data_set.h"
#include "util/error.h"

class vtkPointData;
class vtkPoints;
class vtkPolyData;

namespace rs {

// The messages VTK printed on this thread since the last clear (vtk_loader.cpp's window).
std::string& vtkThreadErrors();
void installVtkOutputWindow();

// Runs a VTK step; VTK errors or allocation failures become an rs::Error about path.
template <typename F>
void runVtk(const std::string& path, const char* what, F&& step) {
  installVtkOutputWindow();
  vtkThreadErrors().clear();
  try {
    step();
  } catch (const std::bad_alloc&) {
    throw errorf("'", path, "': out of memory while ", what);
  }
  if (!vtkThreadErrors().empty()) {
    std::string msg;
    msg.swap(vtkThreadErrors());
    throw errorf("'", path, "': cannot read (", what, "): ", msg);
  }
}

// A VTK polydata's polygons and strips as triangles, its point arrays as fields (surface_loader.cpp).
TriMesh surfaceFromPolyData(vtkPolyData* pd, const std::string& path);

// A dataset's points in double; throws "has no points" where there are none.
std::vector<Vec3d> pointsOf(vtkPoints* pts, const std::string& path);

// A dataset's point arrays as float fields, one per component ("name[c]" for vectors);
// throws where an array's length is not the point count.
std::vector<MeshField> pointFields(vtkPointData* pd, long long np, const std::string& path);

// Throws BudgetError when bytes exceed the options' budget.
void checkBudget(const std::string& path, uint64_t bytes, const LoadOptions& options, const char* what);

// An XML reader (.vtu, .vtp): its header first, the points (24 bytes each) and cells
// (bytesPerCell each) it claims checked against the budget, then the data.
// The XML header's NumberOfComponents values (up to the appended data) must be integers in
// 1..kMaxXmlComponents: VTK 9.1's reader loops for minutes on a huge one (found by
// fuzz_points). Throws rs::Error naming the value.
inline constexpr int kMaxXmlComponents = 1024;
void checkXmlComponents(const std::string& path);

template <typename Reader>
void readXmlWithinBudget(Reader& reader, const std::string& path, const std::string& what, uint64_t bytesPerCell,
                         const LoadOptions& options) {
  checkXmlComponents(path);
  runVtk(path, (what + " header").c_str(), [&] { reader.UpdateInformation(); });
  const auto count = [](auto n) { return uint64_t(n > 0 ? n : 0); };
  checkBudget(path, count(reader.GetNumberOfPoints()) * 24 + count(reader.GetNumberOfCells()) * bytesPerCell,
              options, "the points and cells");
  runVtk(path, what.c_str(), [&] { reader.Update(); });
}

}  // namespace rs

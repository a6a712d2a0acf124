// GlobalCellIds values that are no id (negative, fractional, NaN, 2^53 and above) are data errors
// naming the cell and the array, not undefined conversions (found by fuzz/fuzz_mesh.cpp).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>

#include "node/mesh/MeshReader.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

MeshPartition ConvertTetWithId(double id) {
  vtkNew<vtkPoints> pts;
  for (auto p : {std::array<double, 3>{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}) pts->InsertNextPoint(p.data());
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(pts);
  const vtkIdType ids[4] = {0, 1, 2, 3};
  grid->InsertNextCell(10, 4, ids);  // VTK_TETRA
  vtkNew<vtkDoubleArray> f;
  f->SetName("f");
  for (int i = 0; i < 4; ++i) f->InsertNextValue(i);
  grid->GetPointData()->AddArray(f);
  vtkNew<vtkDoubleArray> gid;
  gid->SetName(kGlobalIdsName);
  gid->InsertNextValue(id);
  grid->GetCellData()->AddArray(gid);
  return ConvertGrid(grid, "grid", {"f", ""}, 0, false);
}

TEST(GlobalIdValues, IntegersInRangeAreIds) {
  EXPECT_EQ(ConvertTetWithId(7.0).CellCount(), 1);
}

TEST(GlobalIdValues, OthersAreDataErrorsNamingTheCell) {
  for (double bad : {-2.0, 0.5, std::nan(""), std::numeric_limits<double>::infinity(), 9007199254740992.0, 1e30}) {
    try {
      ConvertTetWithId(bad);
      ADD_FAILURE() << "GlobalCellIds " << bad << " accepted";
    } catch (const DataError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("cell 0"), std::string::npos) << m;
      EXPECT_NE(m.find(kGlobalIdsName), std::string::npos) << m;
    }
  }
}

}  // namespace
}  // namespace pbvr

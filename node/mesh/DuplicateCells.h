// Duplicate cells (internal to node/mesh): a grid that lists one cell twice is a broken mesh,
// since both copies would be rendered (their extinction adds) where the mesh means one cell.
#pragma once
#include <array>
#include <string>

class vtkUnstructuredGrid;

namespace pbvr::mesh_detail {

// Throws DataError "WHERE cell B repeats cell A (same points ...): a cell listed twice would be
// rendered twice" for the first cell B of `grid` whose type and point ids are those of an earlier
// cell A. Only cells whose type `counted[type]` is true and that are not ghost duplicates count.
// Point ids are compared as a set; a cell that repeats a point id (a degenerate cell) matches
// only a cell with the same ids in the same order. All of the grid's cells are checked, whatever
// range of them a rank keeps, so that every rank count gives the same answer. Expected O(n): one
// hash per cell and a table of 2n slots.
void CheckDuplicateCells(vtkUnstructuredGrid* grid, const std::string& where, const std::array<bool, 256>& counted);

}  // namespace pbvr::mesh_detail

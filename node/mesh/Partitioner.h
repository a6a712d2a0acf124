// `pbvr partition`: splits a mesh into spatially coherent pieces (Morton order of cell centroids),
// written as .vtu pieces plus a .pvtu index, so a big file can be pre-split once.
#pragma once
#include <string>
#include <vector>

namespace pbvr {

// Reads `input` (any format ReadMesh takes) with the chosen point/cell arrays (empty: all), orders
// its cells along a Morton curve of their centroids, cuts `pieces` contiguous runs of equal cell
// count and writes OUT_dir/OUT_stem_<i>.vtu pieces and `outputPvtu`. Each piece carries the cell
// array GlobalCellIds (the input's cell index, or its own GlobalCellIds), so renders of any split
// of the same mesh are identical. Throws DataError/UsageError naming the file or array.
void PartitionMesh(const std::string& input, int pieces, const std::string& outputPvtu,
                   const std::vector<std::string>& arrays);

}  // namespace pbvr

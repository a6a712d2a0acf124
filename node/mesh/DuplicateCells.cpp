// Duplicate cells: one hash per cell of its type and point ids (sorted, unless the cell repeats an
// id), an open-addressing table of cell indices keyed by the hash, and an exact comparison of the
// ids where two hashes agree.
#include "node/mesh/DuplicateCells.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include <vtkCellData.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>

#include "node/mesh/GridArrays.h"
#include "pbvr/Error.hpp"

namespace pbvr::mesh_detail {
namespace {

constexpr int kMaxNodes = 27;  // the triquadratic hexahedron

// What identifies a cell: its type, and its point ids as a set (sorted) or, where an id repeats,
// in their own order.
struct CellKey {
  int type = 0, count = 0;
  bool ordered = false;
  int64_t ids[kMaxNodes];
  bool operator==(const CellKey& o) const {
    return type == o.type && count == o.count && ordered == o.ordered && std::equal(ids, ids + count, o.ids);
  }
};

uint64_t Mix(uint64_t h, uint64_t v) {  // splitmix64's finaliser over a running sum
  h += v + 0x9E3779B97F4A7C15ull;
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  return h ^ (h >> 31);
}

uint64_t HashOf(const CellKey& k) {
  uint64_t h = Mix(uint64_t(k.type) << 1 | uint64_t(k.ordered), uint64_t(k.count));
  for (int i = 0; i < k.count; ++i) h = Mix(h, uint64_t(k.ids[i]));
  return h;
}

std::string PointsText(const CellKey& k) {
  std::string s;
  for (int i = 0; i < k.count; ++i) {
    if (i) s += ' ';
    s += std::to_string(k.ids[i]);
  }
  return s;
}

template <typename Offset, typename Id>
void Check(vtkUnstructuredGrid* grid, const std::string& where, const std::array<bool, 256>& counted,
           const Offset* off, const Id* conn) {
  const int64_t n = grid->GetNumberOfCells();
  using Slot = uint64_t;
  const uint8_t* types = grid->GetCellTypesArray()->GetPointer(0);
  const uint8_t* ghosts = nullptr;
  if (auto* g = vtkUnsignedCharArray::SafeDownCast(grid->GetCellData()->GetArray(vtkDataSetAttributes::GhostArrayName())))
    ghosts = g->GetPointer(0);
  // false: the cell does not count (a skipped type, a ghost copy, a node count no type has).
  const auto keyOf = [&](int64_t c, CellKey& k) {
    if (!counted[types[c]] || (ghosts && (ghosts[c] & vtkDataSetAttributes::DUPLICATECELL))) return false;
    const int64_t b = int64_t(off[c]), count = int64_t(off[c + 1]) - b;
    if (count <= 0 || count > kMaxNodes) return false;  // the conversion names the cell
    k.type = types[c];
    k.count = int(count);
    for (int i = 0; i < k.count; ++i) k.ids[i] = int64_t(conn[b + i]);
    int64_t sorted[kMaxNodes];
    std::copy(k.ids, k.ids + k.count, sorted);
    std::sort(sorted, sorted + k.count);
    k.ordered = std::adjacent_find(sorted, sorted + k.count) != sorted + k.count;
    if (!k.ordered) std::copy(sorted, sorted + k.count, k.ids);
    return true;
  };
  // The hashes first (a sequential pass), then the table, its slots fetched ahead of use: the
  // table's random accesses are the cost.
  std::vector<uint64_t> hashes(size_t(n), 0);  // 0: the cell does not count
  CellKey key, other;
  for (int64_t c = 0; c < n; ++c)
    if (keyOf(c, key)) hashes[size_t(c)] = std::max<uint64_t>(HashOf(key), 1);
  size_t slots = 2;
  while (slots < 2 * size_t(n)) slots *= 2;
  const size_t mask = slots - 1;
  // A slot: the hash's top 32 bits and the cell index + 1 (0: empty), so that a probe past another
  // cell's slot rarely reads that cell's hash.
  std::vector<Slot> table(slots, 0);
  constexpr int kAhead = 16;
  for (int64_t c = 0; c < n; ++c) {
    if (c + kAhead < n) __builtin_prefetch(&table[size_t(hashes[size_t(c + kAhead)]) & mask]);
    const uint64_t h = hashes[size_t(c)];
    if (h == 0) continue;
    const Slot mine = Slot(h >> 32) << 32 | Slot(c + 1);
    size_t s = size_t(h) & mask;
    for (; table[s] != 0; s = (s + 1) & mask) {
      if ((table[s] ^ mine) >> 32) continue;
      const int64_t a = int64_t(table[s] & 0xFFFFFFFFu) - 1;
      if (hashes[size_t(a)] != h || !keyOf(c, key) || !keyOf(a, other) || !(other == key)) continue;
      throw DataError(where + "cell " + std::to_string(c) + " repeats cell " + std::to_string(a) + " (same points " +
                      PointsText(key) + "): a cell listed twice would be rendered twice");
    }
    table[s] = mine;
  }
}

}  // namespace

void CheckDuplicateCells(vtkUnstructuredGrid* grid, const std::string& where, const std::array<bool, 256>& counted) {
  if (grid->GetNumberOfCells() < 2) return;
  if (grid->GetNumberOfCells() >= int64_t(std::numeric_limits<uint32_t>::max()))  // the slots' 32-bit index
    throw DataError(where + "more than 2^32 - 2 cells in one grid");
  VisitCellArrays(grid->GetCells(), [&](const auto* off, const auto* conn) {
    using Offset = std::remove_cv_t<std::remove_pointer_t<decltype(off)>>;
    using Id = std::remove_cv_t<std::remove_pointer_t<decltype(conn)>>;
    Check<Offset, Id>(grid, where, counted, off, conn);
  });
}

}  // namespace pbvr::mesh_detail

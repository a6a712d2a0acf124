// The API drivers' shared pieces: a failure counter and a generated box mesh handed to
// pbvr::MeshView as plain arrays, as a simulation would hand its own.
#ifndef PBVR_TESTS_API_BOX_MESH_H
#define PBVR_TESTS_API_BOX_MESH_H

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <pbvr/pbvr.hpp>

namespace box_mesh {

inline int failures = 0;
inline void Check(bool ok, const std::string& what, int rank) {
  if (ok) return;
  ++failures;
  std::fprintf(stderr, "rank %d: FAIL: %s\n", rank, what.c_str());
}

struct Box {
  std::vector<double> xyz, field;
  std::vector<int64_t> conn, offsets{0};
  std::vector<uint8_t> types;
  std::vector<uint64_t> ids;
};

// n^3 cubes over [-0.5, 0.5]^3, each a hexahedron or six tetrahedra, with the point field
// exp(-sharpness |x - (0.15, 0, 0)|^2); this rank's cells are a contiguous range of them.
inline Box MakeBox(int n, bool hex, double sharpness, int rank, int size) {
  Box b;
  const auto idx = [n](int i, int j, int k) { return int64_t((k * (n + 1) + j) * (n + 1) + i); };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double x = double(i) / n - 0.5, y = double(j) / n - 0.5, z = double(k) / n - 0.5;
        b.xyz.insert(b.xyz.end(), {x, y, z});
        b.field.push_back(std::exp(-sharpness * ((x - 0.15) * (x - 0.15) + y * y + z * z)));
      }
  const int per = hex ? 1 : 6;
  const int64_t cells = int64_t(per) * n * n * n, first = cells * rank / size, last = cells * (rank + 1) / size;
  int64_t c = 0;
  const auto add = [&](const int64_t* nodes, int count, uint8_t type) {
    if (c >= first && c < last) {
      b.conn.insert(b.conn.end(), nodes, nodes + count);
      b.offsets.push_back(int64_t(b.conn.size()));
      b.types.push_back(type);
      b.ids.push_back(uint64_t(c));
    }
    ++c;
  };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int64_t a = idx(i, j, k), bb = idx(i + 1, j, k), cc = idx(i + 1, j + 1, k), d = idx(i, j + 1, k);
        const int64_t e = idx(i, j, k + 1), f = idx(i + 1, j, k + 1), g = idx(i + 1, j + 1, k + 1), h = idx(i, j + 1, k + 1);
        if (hex) {
          const int64_t nodes[8] = {a, bb, cc, d, e, f, g, h};
          add(nodes, 8, pbvr::cell::kHexahedron);
          continue;
        }
        const int64_t tets[6][4] = {{a, bb, cc, g}, {a, cc, d, g}, {a, d, h, g}, {a, h, e, g}, {a, e, f, g}, {a, f, bb, g}};
        for (const auto& t : tets) add(t, 4, pbvr::cell::kTetra);
      }
  return b;
}

}  // namespace box_mesh

#endif

// A cheap test that a .vtu piece holds the same points and cells as another (internal to
// node/mesh): its point and cell counts and a hash of the stored bytes of its <Points> and
// <Cells> arrays (encoding attributes included), read without decoding them. Equal fingerprints
// mean equal geometry; a change of the stored bytes, even one that decodes to the same values,
// counts as a change (the step is then read whole).
#pragma once
#include <cstdint>
#include <string>

namespace pbvr::mesh_detail {

struct GeometryFingerprint {
  bool valid = false;  // false: the file's layout was not understood (always read whole)
  int64_t points = -1, cells = -1;
  uint64_t hash = 0;
  bool operator==(const GeometryFingerprint& o) const {
    return valid && o.valid && points == o.points && cells == o.cells && hash == o.hash;
  }
};

// The fingerprint of a one-piece .vtu (invalid for anything else).
GeometryFingerprint FingerprintVtu(const std::string& path);

}  // namespace pbvr::mesh_detail

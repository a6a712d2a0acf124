// Checks that the pieces a .pvtu lists belong together (internal to node/mesh), before any piece is
// read: no piece listed twice (the same file after following links: device and inode), and every
// point or cell array declared alike in all pieces and in the index (association and component
// count; for GlobalCellIds also the type, since ids must be read exactly). Each throws DataError
// naming the .pvtu, the piece and the array.
#pragma once
#include <string>
#include <vector>

namespace pbvr::mesh_detail {

// A .vtu's XML before its appended data (at most its first MiB), after checking that it is complete.
std::string PieceHead(const std::string& piece);

// `pieces` as PvtuPieces resolves them; `heads[i]`: PieceHead(pieces[i]).
void CheckPvtuPieces(const std::string& pvtu, const std::vector<std::string>& pieces,
                     const std::vector<std::string>& heads);
// The same, reading the heads.
void CheckPvtuPieces(const std::string& pvtu, const std::vector<std::string>& pieces);

}  // namespace pbvr::mesh_detail

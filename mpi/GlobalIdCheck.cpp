#include "mpi/GlobalIdCheck.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "mpi/CollectiveErrors.h"
#include "pbvr/Error.hpp"

namespace pbvr {
namespace {

// splitmix64's finaliser: owners spread evenly whatever the ids' pattern.
uint64_t Mix(uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// Where this rank's cell with id `id` came from ("PATH: piece 3"), or "" if it holds none.
std::string SourceOf(const MeshPartition& mesh, uint64_t id) {
  const auto it = std::find(mesh.globalCellIds.begin(), mesh.globalCellIds.end(), id);
  if (it == mesh.globalCellIds.end()) return "";
  const int64_t cell = it - mesh.globalCellIds.begin();
  std::string where;
  for (const auto& [first, label] : mesh.idSources)
    if (first <= cell) where = label;
  while (!where.empty() && (where.back() == ' ' || where.back() == ':')) where.pop_back();
  return where.empty() ? "a mesh view" : where;
}

}  // namespace

void CheckGlobalIdsAcrossRanks(const MeshPartition& mesh, MPI_Comm comm) {
  int size, rank;
  MPI_Comm_size(comm, &size);
  MPI_Comm_rank(comm, &rank);
  int given = mesh.idsGiven ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &given, 1, MPI_INT, MPI_MAX, comm);
  if (size < 2 || !given) return;
  // Ids to their owners.
  std::vector<int> sendCounts(size, 0), recvCounts(size), sendOffsets(size + 1, 0), recvOffsets(size + 1, 0);
  for (uint64_t id : mesh.globalCellIds) ++sendCounts[Mix(id) % uint64_t(size)];
  for (int r = 0; r < size; ++r) sendOffsets[r + 1] = sendOffsets[r] + sendCounts[r];
  std::vector<uint64_t> send(mesh.globalCellIds.size());
  std::vector<int> at(sendOffsets.begin(), sendOffsets.end() - 1);
  for (uint64_t id : mesh.globalCellIds) send[size_t(at[Mix(id) % uint64_t(size)]++)] = id;
  MPI_Alltoall(sendCounts.data(), 1, MPI_INT, recvCounts.data(), 1, MPI_INT, comm);
  for (int r = 0; r < size; ++r) recvOffsets[r + 1] = recvOffsets[r] + recvCounts[r];
  std::vector<uint64_t> mine(size_t(recvOffsets[size]));
  MPI_Alltoallv(send.data(), sendCounts.data(), sendOffsets.data(), MPI_UINT64_T, mine.data(), recvCounts.data(),
                recvOffsets.data(), MPI_UINT64_T, comm);
  std::sort(mine.begin(), mine.end());
  uint64_t repeated = std::numeric_limits<uint64_t>::max();
  const auto dup = std::adjacent_find(mine.begin(), mine.end());
  if (dup != mine.end()) repeated = *dup;
  MPI_Allreduce(MPI_IN_PLACE, &repeated, 1, MPI_UINT64_T, MPI_MIN, comm);
  if (repeated == std::numeric_limits<uint64_t>::max()) return;
  // Every rank names where it holds the id; all ranks then raise the same message.
  const std::string here = SourceOf(mesh, repeated);
  int length = int(here.size());
  std::vector<int> lengths(size), offsets(size + 1, 0);
  MPI_Allgather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, comm);
  for (int r = 0; r < size; ++r) offsets[r + 1] = offsets[r] + lengths[r];
  std::string all(size_t(offsets[size]), '\0');
  MPI_Allgatherv(here.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, comm);
  std::vector<std::string> holders;
  for (int r = 0; r < size; ++r)
    if (lengths[r] > 0) holders.push_back(all.substr(size_t(offsets[r]), size_t(lengths[r])));
  const std::string first = holders.empty() ? "a cell" : holders[0];
  const std::string second = holders.size() > 1 ? holders[1] : first;
  RunAgreed(comm, [&] {
    throw DataError(first + ": GlobalCellIds value " + std::to_string(repeated & ((uint64_t(1) << 56) - 1)) +
                    " repeats the id of a cell in " + second + " (global cell ids must be unique)");
  });
}

}  // namespace pbvr

// Small generated meshes for the tests: box meshes split into VTK cells, and their writers.
#include "tests/TestMeshes.h"

#include <fcntl.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <vector>

#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkExodusIIWriter.h>
#include <vtkIdList.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGridWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>

namespace pbvr::test {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

// det[a b c]: six times the signed volume of the tet spanned by a, b, c.
double Det(const Vec3& a, const Vec3& b, const Vec3& c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
}

// Builds the cells of one box; corners are addressed by bits (x + 2y + 4z) of the unit cube.
class BoxBuilder {
 public:
  BoxBuilder(const Box& box, int nx, int ny, int nz) : box_(box), n_{nx, ny, nz} {
    grid_ = vtkSmartPointer<vtkUnstructuredGrid>::New();
    for (int k = 0; k <= nz; ++k)
      for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) points_->InsertNextPoint(Lattice(i, j, k).data());
  }

  void AddCube(int i, int j, int k, CubeSplit split) {
    std::array<vtkIdType, 8> c;  // corner by bits
    for (int b = 0; b < 8; ++b) c[b] = Id(i + (b & 1), j + (b >> 1 & 1), k + (b >> 2 & 1));
    switch (split) {
      case CubeSplit::kHex: return Cell(VTK_HEXAHEDRON, {c[0], c[1], c[3], c[2], c[4], c[5], c[7], c[6]});
      case CubeSplit::kFiveTets: return FiveTets(c, (i + j + k) % 2);
      case CubeSplit::kSixTets: return SixTets(c);
      case CubeSplit::kTwoWedges:
        Wedge({c[0], c[1], c[2], c[4], c[5], c[6]});
        return Wedge({c[1], c[3], c[2], c[5], c[7], c[6]});
      case CubeSplit::kSixPyramids: return SixPyramids(c, i, j, k);
      case CubeSplit::kMixed: break;  // resolved per cube by MakeBoxMesh
    }
  }

  vtkSmartPointer<vtkUnstructuredGrid> Finish() {
    grid_->SetPoints(points_);
    return grid_;
  }

 private:
  Vec3 Lattice(double i, double j, double k) const {
    const double t[3] = {i / n_[0], j / n_[1], k / n_[2]};
    Vec3 x;
    for (int d = 0; d < 3; ++d) x[d] = box_.lo[d] + (box_.hi[d] - box_.lo[d]) * t[d];
    return x;
  }
  vtkIdType Id(int i, int j, int k) const { return i + (n_[0] + 1) * (j + (n_[1] + 1) * static_cast<vtkIdType>(k)); }
  Vec3 P(vtkIdType id) const {
    Vec3 x;
    points_->GetPoint(id, x.data());
    return x;
  }
  void Cell(int type, std::vector<vtkIdType> ids) { grid_->InsertNextCell(type, static_cast<vtkIdType>(ids.size()), ids.data()); }

  // Tets positive: det(p1-p0, p2-p0, p3-p0) > 0.
  void Tet(std::array<vtkIdType, 4> t) {
    if (Det(Sub(P(t[1]), P(t[0])), Sub(P(t[2]), P(t[0])), Sub(P(t[3]), P(t[0]))) < 0) std::swap(t[1], t[2]);
    Cell(VTK_TETRA, {t.begin(), t.end()});
  }
  // VTK-valid wedge (vtkCellValidator): triangle 0,1,2 seen from 3,4,5 is clockwise, i.e. its
  // right-hand normal points out of the cell. Note this is det(p1-p0, p2-p0, p3-p0) < 0.
  void Wedge(std::array<vtkIdType, 6> w) {
    if (Det(Sub(P(w[1]), P(w[0])), Sub(P(w[2]), P(w[0])), Sub(P(w[3]), P(w[0]))) > 0) {
      std::swap(w[1], w[2]);
      std::swap(w[4], w[5]);
    }
    Cell(VTK_WEDGE, {w.begin(), w.end()});
  }
  // Pyramid base 0,1,2,3 counter-clockwise seen from the apex 4.
  void Pyramid(std::array<vtkIdType, 5> p) {
    if (Det(Sub(P(p[1]), P(p[0])), Sub(P(p[3]), P(p[0])), Sub(P(p[4]), P(p[0]))) < 0) std::swap(p[1], p[3]);
    Cell(VTK_PYRAMID, {p.begin(), p.end()});
  }

  // Central tet on the even corners plus four corner tets; `odd` mirrors it in x so that
  // neighbouring cubes share face diagonals.
  void FiveTets(const std::array<vtkIdType, 8>& c, int odd) {
    auto C = [&](int b) { return c[b ^ odd]; };
    Tet({C(0), C(3), C(5), C(6)});
    Tet({C(1), C(0), C(3), C(5)});
    Tet({C(2), C(0), C(3), C(6)});
    Tet({C(4), C(0), C(5), C(6)});
    Tet({C(7), C(3), C(5), C(6)});
  }
  // Kuhn split: the six monotone paths from corner 0 to corner 7.
  void SixTets(const std::array<vtkIdType, 8>& c) {
    for (int a : {1, 2, 4})
      for (int b : {1, 2, 4})
        if (a != b) Tet({c[0], c[a], c[a | b], c[7]});
  }
  // One pyramid per face, apex at a new point in the cube centre.
  void SixPyramids(const std::array<vtkIdType, 8>& c, int i, int j, int k) {
    const Vec3 centre = Lattice(i + 0.5, j + 0.5, k + 0.5);
    const vtkIdType apex = points_->InsertNextPoint(centre.data());
    for (int axis = 0; axis < 3; ++axis) {
      const int u = 1 << ((axis + 1) % 3), v = 1 << ((axis + 2) % 3), w = 1 << axis;
      for (int side : {0, w}) Pyramid({c[side], c[side | u], c[side | u | v], c[side | v], apex});
    }
  }

  Box box_;
  int n_[3];
  vtkNew<vtkPoints> points_;
  vtkSmartPointer<vtkUnstructuredGrid> grid_;
};

std::string Lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

// XML type names as vtkXMLWriter writes them.
std::string XmlTypeName(vtkDataArray* a) {
  switch (a->GetDataType()) {
    case VTK_FLOAT: return "Float32";
    case VTK_DOUBLE: return "Float64";
    case VTK_CHAR:
    case VTK_SIGNED_CHAR: return "Int8";
    case VTK_UNSIGNED_CHAR: return "UInt8";
    case VTK_SHORT: return "Int16";
    case VTK_UNSIGNED_SHORT: return "UInt16";
    case VTK_INT: return "Int32";
    case VTK_UNSIGNED_INT: return "UInt32";
    case VTK_UNSIGNED_LONG:
    case VTK_UNSIGNED_LONG_LONG: return "UInt64";
    default: return "Int64";  // long, long long, vtkIdType
  }
}

void WriteArrayHeaders(std::ofstream& out, const char* tag, vtkFieldData* fd) {
  out << "    <" << tag << ">\n";
  for (int i = 0; i < fd->GetNumberOfArrays(); ++i) {
    vtkDataArray* a = fd->GetArray(i);
    if (!a) continue;
    out << "      <PDataArray type=\"" << XmlTypeName(a) << "\" Name=\"" << a->GetName()
        << "\" NumberOfComponents=\"" << a->GetNumberOfComponents() << "\"/>\n";
  }
  out << "    </" << tag << ">\n";
}

void WriteVtu(vtkUnstructuredGrid* grid, const std::string& path) {
  vtkNew<vtkXMLUnstructuredGridWriter> w;
  w->SetInputData(grid);
  w->SetFileName(path.c_str());
  w->SetDataModeToAppended();
  w->EncodeAppendedDataOff();
  w->SetCompressorTypeToNone();
  if (!w->Write()) throw std::runtime_error("cannot write " + path);
}

void WriteLegacy(vtkUnstructuredGrid* grid, const std::string& path) {
  vtkNew<vtkUnstructuredGridWriter> w;
  w->SetInputData(grid);
  w->SetFileName(path.c_str());
  w->SetFileTypeToBinary();
  if (!w->Write()) throw std::runtime_error("cannot write " + path);
}

// Runs `write` with file descriptor 2 on /dev/null: the Exodus C library prints warnings such as
// "no global variables specified" straight to stderr.
bool WithoutStderr(const std::function<bool()>& write) {
  std::fflush(stderr);
  const int saved = dup(2), null = open("/dev/null", O_WRONLY);
  if (saved >= 0 && null >= 0) dup2(null, 2);
  const bool ok = write();
  std::fflush(stderr);
  if (saved >= 0) {
    dup2(saved, 2);
    close(saved);
  }
  if (null >= 0) close(null);
  return ok;
}

// vtkExodusIIWriter needs an ObjectId cell array (the block id); it writes one block per cell type.
void WriteExodus(vtkUnstructuredGrid* grid, const std::string& path) {
  vtkNew<vtkUnstructuredGrid> copy;
  copy->ShallowCopy(grid);
  if (!copy->GetCellData()->GetArray("ObjectId")) {
    vtkNew<vtkIntArray> ids;
    ids->SetName("ObjectId");
    ids->SetNumberOfTuples(copy->GetNumberOfCells());
    ids->FillValue(1);
    copy->GetCellData()->AddArray(ids);
  }
  vtkNew<vtkExodusIIWriter> w;
  w->SetInputData(copy);
  w->SetFileName(path.c_str());
  w->WriteAllTimeStepsOff();
  if (!WithoutStderr([&] { return w->Write() != 0; })) throw std::runtime_error("cannot write " + path);
}

// Cells [from, to) of `grid` with only the points they use, as vtkExtractCells would cut them
// (that filter lives in VTK::FiltersExtraction, which the project does not link).
vtkSmartPointer<vtkUnstructuredGrid> ExtractCellRange(vtkUnstructuredGrid* grid, vtkIdType from, vtkIdType to) {
  auto piece = vtkSmartPointer<vtkUnstructuredGrid>::New();
  vtkNew<vtkPoints> points;
  points->SetDataType(grid->GetPoints()->GetDataType());
  vtkPointData *inPd = grid->GetPointData(), *outPd = piece->GetPointData();
  vtkCellData *inCd = grid->GetCellData(), *outCd = piece->GetCellData();
  outPd->CopyAllocate(inPd);
  outCd->CopyAllocate(inCd);
  std::vector<vtkIdType> map(grid->GetNumberOfPoints(), -1);
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = from; c < to; ++c) {
    grid->GetCellPoints(c, ids);
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k) {
      vtkIdType& id = map[ids->GetId(k)];
      if (id < 0) {
        id = points->InsertNextPoint(grid->GetPoint(ids->GetId(k)));
        outPd->CopyData(inPd, ids->GetId(k), id);
      }
      ids->SetId(k, id);
    }
    outCd->CopyData(inCd, c, piece->InsertNextCell(grid->GetCellType(c), ids));
  }
  piece->SetPoints(points);
  return piece;
}

}  // namespace

vtkSmartPointer<vtkUnstructuredGrid> MakeBoxMesh(const Box& box, int nx, int ny, int nz, CubeSplit split) {
  BoxBuilder builder(box, nx, ny, nz);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        constexpr CubeSplit kCycle[] = {CubeSplit::kHex, CubeSplit::kSixTets, CubeSplit::kTwoWedges,
                                        CubeSplit::kSixPyramids};
        builder.AddCube(i, j, k, split == CubeSplit::kMixed ? kCycle[(i + j + k) % 4] : split);
      }
  return builder.Finish();
}

void AddLinearPointField(vtkUnstructuredGrid* grid, const std::string& name, double a, std::array<double, 3> grad) {
  vtkNew<vtkDoubleArray> values;
  values->SetName(name.c_str());
  values->SetNumberOfTuples(grid->GetNumberOfPoints());
  for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
    double x[3];
    grid->GetPoint(p, x);
    values->SetValue(p, a + grad[0] * x[0] + grad[1] * x[1] + grad[2] * x[2]);
  }
  grid->GetPointData()->RemoveArray(name.c_str());
  grid->GetPointData()->AddArray(values);
}

void WriteMesh(vtkUnstructuredGrid* grid, const std::string& path) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext == ".vtu") return WriteVtu(grid, path);
  if (ext == ".vtk") return WriteLegacy(grid, path);
  if (ext == ".exo" || ext == ".e" || ext == ".ex2") return WriteExodus(grid, path);
  throw std::runtime_error("WriteMesh: unknown extension " + path);
}

// vtkXMLPUnstructuredGridWriter writes the whole in-memory grid into every piece, so the pieces
// are cut by hand and the .pvtu index is written by hand too.
void WritePvtu(vtkUnstructuredGrid* grid, const std::string& pvtuPath, int pieces) {
  const std::filesystem::path index(pvtuPath);
  const std::string stem = index.stem().string();
  const vtkIdType n = grid->GetNumberOfCells();
  vtkSmartPointer<vtkUnstructuredGrid> first;
  std::vector<std::string> sources;
  for (int p = 0; p < pieces; ++p) {
    const vtkIdType from = n * p / pieces, to = n * (p + 1) / pieces;  // [from, to)
    vtkSmartPointer<vtkUnstructuredGrid> piece = ExtractCellRange(grid, from, to);
    sources.push_back(stem + "_" + std::to_string(p) + ".vtu");
    WriteVtu(piece, (index.parent_path() / sources.back()).string());
    if (!first) first = piece;
  }
  std::ofstream out(pvtuPath);
  out << "<?xml version=\"1.0\"?>\n"
      << "<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      << "  <PUnstructuredGrid GhostLevel=\"0\">\n";
  WriteArrayHeaders(out, "PPointData", first->GetPointData());
  WriteArrayHeaders(out, "PCellData", first->GetCellData());
  out << "    <PPoints>\n      <PDataArray type=\"" << XmlTypeName(grid->GetPoints()->GetData())
      << "\" Name=\"Points\" NumberOfComponents=\"3\"/>\n    </PPoints>\n";
  for (const std::string& s : sources) out << "    <Piece Source=\"" << s << "\"/>\n";
  out << "  </PUnstructuredGrid>\n</VTKFile>\n";
  if (!out) throw std::runtime_error("cannot write " + pvtuPath);
}

std::string MakeTempDir(const std::string& tag) {
  std::string pattern = "/tmp/pbvr-" + tag + "-XXXXXX";
  if (!mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed for " + pattern);
  return pattern;
}

std::string SplitName(CubeSplit s) {
  switch (s) {
    case CubeSplit::kHex: return "Hex";
    case CubeSplit::kFiveTets: return "FiveTets";
    case CubeSplit::kSixTets: return "SixTets";
    case CubeSplit::kTwoWedges: return "TwoWedges";
    case CubeSplit::kSixPyramids: return "SixPyramids";
    case CubeSplit::kMixed: return "Mixed";
  }
  return "?";
}

}  // namespace pbvr::test

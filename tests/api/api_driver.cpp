// Drives the public APIs under mpirun for tests/test_library.cpp: reads a .vtu with VTK (as a
// simulation would hold its arrays), hands each rank a contiguous range of its cells as a mesh
// view (global ids = file index), renders one frame and writes it on rank 0.
//
//   pbvr_api_driver MODE MESH.vtu FIELD FRAME.json OUT [BAD]
//
// MODE: cpp (C++ API), c (C API), cpp-update / c-update (set the mesh with the field scaled by 0.5,
// then update it to the file's values before rendering), cpp-float (the field as float),
// cpp-borrow (as float, borrowed: read in place; set with half the values, then updated),
// cpp-own-device (on an OpenCL context and device the driver makes itself), cpp-colour / c-colour
// (the colour from a second field, MeshView::colorField / pbvr_set_mesh_colored: half the values).
// BAD, applied on the last rank only: none, nan (a NaN in a used point's value), point-id (a
// connectivity entry past the points), sizes (field tuples one short), cell-type (type 42),
// offsets (offsets past the connectivity), null-points.
// On an error every rank prints "rank R: KIND: message" on stderr and exits with the error's code.
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <vtkCellArray.h>
#include <vtkDataArray.h>
#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#define CL_TARGET_OPENCL_VERSION 300
#include <CL/cl.h>

#include <pbvr/pbvr.h>
#include <pbvr/pbvr.hpp>

namespace {

struct Arrays {
  std::vector<double> xyz, field;
  std::vector<int64_t> connectivity, offsets{0};
  std::vector<uint8_t> types;
  std::vector<uint64_t> ids;
};

Arrays ReadRange(const std::string& path, const std::string& field, int rank, int size) {
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkUnstructuredGrid* g = reader->GetOutput();
  Arrays a;
  const vtkIdType np = g->GetNumberOfPoints(), nc = g->GetNumberOfCells();
  for (vtkIdType p = 0; p < np; ++p) {
    double x[3];
    g->GetPoint(p, x);
    a.xyz.insert(a.xyz.end(), x, x + 3);
  }
  vtkDataArray* f = g->GetPointData()->GetArray(field.c_str());
  for (vtkIdType p = 0; p < np; ++p) a.field.push_back(f->GetComponent(p, 0));
  const vtkIdType first = nc * rank / size, last = nc * (rank + 1) / size;
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = first; c < last; ++c) {
    g->GetCellPoints(c, ids);
    for (vtkIdType k = 0; k < ids->GetNumberOfIds(); ++k) a.connectivity.push_back(ids->GetId(k));
    a.offsets.push_back(int64_t(a.connectivity.size()));
    a.types.push_back(uint8_t(g->GetCellType(c)));
    a.ids.push_back(uint64_t(c));
  }
  return a;
}

void MakeBad(const std::string& bad, Arrays& a, pbvr::MeshView& v) {
  if (bad == "nan") a.field[size_t(a.connectivity.at(0))] = std::nan("");
  else if (bad == "point-id") a.connectivity.at(0) = int64_t(a.xyz.size() / 3) + 5;
  else if (bad == "sizes") v.field.tuples -= 1;
  else if (bad == "cell-type") a.types.at(0) = 42;
  else if (bad == "offsets") a.offsets.back() += 3;
  else if (bad == "null-points") v.points = nullptr;
}

pbvr::MeshView ViewOf(const Arrays& a) {
  pbvr::MeshView v;
  v.points = a.xyz.data();
  v.pointCount = int64_t(a.xyz.size() / 3);
  v.connectivity = a.connectivity.data();
  v.connectivitySize = int64_t(a.connectivity.size());
  v.offsets = a.offsets.data();
  v.cellTypes = a.types.data();
  v.cellCount = int64_t(a.types.size());
  v.globalCellIds = a.ids.data();
  v.field.values = a.field.data();
  v.field.tuples = v.pointCount;
  v.field.name = "f";
  return v;
}

pbvr_mesh_view CViewOf(const pbvr::MeshView& v) {
  pbvr_mesh_view c = pbvr_mesh_view_default();
  c.points = v.points;
  c.point_count = v.pointCount;
  c.connectivity = v.connectivity;
  c.connectivity_size = v.connectivitySize;
  c.offsets = v.offsets;
  c.cell_types = v.cellTypes;
  c.cell_count = v.cellCount;
  c.global_cell_ids = v.globalCellIds;
  c.field.values = v.field.values;
  c.field.tuples = v.field.tuples;
  c.field.name = "f";
  return c;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const char* KindOf(int code) {
  switch (code) {
    case PBVR_ERROR_USAGE: return "UsageError";
    case PBVR_ERROR_DATA: return "DataError";
    case PBVR_ERROR_DEVICE: return "DeviceError";
    default: return "InternalError";
  }
}

// The first device of the first platform, in a context of our own (as a code that already uses
// OpenCL would hand pbvr its own).
pbvr::DeviceOptions OwnDevice() {
  cl_platform_id platform;
  cl_device_id device;
  cl_uint n = 0;
  pbvr::DeviceOptions d;
  if (clGetPlatformIDs(1, &platform, &n) != CL_SUCCESS || n == 0) return d;
  if (clGetDeviceIDs(platform, CL_DEVICE_TYPE_ALL, 1, &device, &n) != CL_SUCCESS || n == 0) return d;
  cl_int err;
  cl_context context = clCreateContext(nullptr, 1, &device, nullptr, nullptr, &err);
  if (err != CL_SUCCESS) return d;
  d.context = context;
  d.device = device;
  return d;
}

int RunCpp(const std::string& mode, const pbvr::MeshView& view, const std::vector<double>& half,
           const std::string& frameJson, const std::string& out, int rank) {
  pbvr::RendererOptions options;
  if (mode == "cpp-own-device") {
    options.device = OwnDevice();
    if (!options.device.context) throw pbvr::DeviceError("the driver found no OpenCL device");
  }
  pbvr::Renderer r(MPI_COMM_WORLD, options);
  if (options.device.context) clReleaseContext(options.device.context);  // pbvr retained it
  const size_t n = size_t(view.field.tuples);
  std::vector<float> f32(n), half32(n);
  for (size_t i = 0; i < n; ++i) {
    f32[i] = float(static_cast<const double*>(view.field.values)[i]);
    half32[i] = float(half[i]);
  }
  if (mode == "cpp-float" || mode == "cpp-borrow") {
    pbvr::MeshView v = view;
    v.field.type = pbvr::ValueType::kFloat32;
    v.field.borrow = mode == "cpp-borrow";
    v.field.values = v.field.borrow ? half32.data() : f32.data();
    r.SetMesh(v);
    v.field.values = f32.data();
    if (v.field.borrow) r.UpdateField(v.field);
  } else if (mode == "cpp-colour") {
    pbvr::MeshView v = view;
    v.colorField = view.field;
    v.colorField->values = half.data();
    v.colorField->name = "half";
    r.SetMesh(v);
  } else if (mode == "cpp-update") {
    pbvr::MeshView first = view;
    first.field.values = half.data();
    r.SetMesh(first);
    r.UpdateField(view.field);
  } else {
    r.SetMesh(view);
  }
  const pbvr::Frame f = r.Render(pbvr::ParseFrameSettings(frameJson));
  if (rank == 0) pbvr::WriteImage(f.image, out);
  return 0;
}

int RunC(const std::string& mode, const pbvr::MeshView& view, const std::vector<double>& half,
         const std::string& frameJson, const std::string& out, int rank) {
  pbvr_renderer* r = nullptr;
  int code = pbvr_create(MPI_COMM_WORLD, nullptr, &r);
  pbvr_mesh_view c = CViewOf(view);
  if (code == PBVR_OK && mode == "c-update") {
    pbvr_mesh_view first = c;
    first.field.values = half.data();
    code = pbvr_set_mesh(r, &first);
    if (code == PBVR_OK) code = pbvr_update_field(r, view.field.values);
  } else if (code == PBVR_OK && mode == "c-colour") {
    pbvr_field_view colour = c.field;
    colour.values = half.data();
    code = pbvr_set_mesh_colored(r, &c, &colour);
  } else if (code == PBVR_OK) {
    code = pbvr_set_mesh(r, &c);
  }
  pbvr_image* img = nullptr;
  if (code == PBVR_OK) code = pbvr_render(r, frameJson.c_str(), &img);
  if (code == PBVR_OK && rank == 0) code = pbvr_image_write(img, out.c_str());
  if (code == PBVR_OK) {
    int w = 0, h = 0;
    const float* px = nullptr;
    pbvr_image_pixels(img, &w, &h, &px);
    if (rank == 0 && (!px || w <= 0 || h <= 0)) code = PBVR_ERROR_INTERNAL;
  }
  if (code != PBVR_OK) std::fprintf(stderr, "rank %d: %s: %s\n", rank, KindOf(code), pbvr_last_error());
  pbvr_image_free(img);
  pbvr_destroy(r);
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (argc < 6) {
    std::fprintf(stderr, "usage: pbvr_api_driver MODE MESH FIELD FRAME.json OUT [BAD]\n");
    MPI_Finalize();
    return 2;
  }
  const std::string mode = argv[1], bad = argc > 6 ? argv[6] : "none";
  Arrays a = ReadRange(argv[2], argv[3], rank, size);
  std::vector<double> half(a.field.size());
  for (size_t i = 0; i < half.size(); ++i) half[i] = 0.5 * a.field[i];
  pbvr::MeshView view = ViewOf(a);
  if (rank == size - 1) MakeBad(bad, a, view);
  const std::string frame = ReadText(argv[4]);
  int code = 0;
  if (mode == "c" || mode == "c-update" || mode == "c-colour") {
    code = RunC(mode, view, half, frame, argv[5], rank);
  } else {
    try {
      code = RunCpp(mode, view, half, frame, argv[5], rank);
    } catch (const pbvr::Error& e) {
      const int c = dynamic_cast<const pbvr::UsageError*>(&e) ? 2 : dynamic_cast<const pbvr::DataError*>(&e) ? 3
                    : dynamic_cast<const pbvr::DeviceError*>(&e) ? 4 : 1;
      std::fprintf(stderr, "rank %d: %s%s: %s\n", rank, KindOf(c), e.EveryRank() ? "" : " (this rank only)", e.what());
      code = c;
    }
  }
  MPI_Finalize();
  return code;
}

// In-situ rendering from a simulation's own arrays, through pbvr's C++ API.
//
// A small MPI heat simulation: the unit cube as an n^3 grid of points, each grid cube split into
// 6 tetrahedra, cut into slabs along x (rank r owns the cubes [i0, i1) and their points). The
// temperature lives on the points and advances by explicit finite differences (heat equation with
// a heater that circles the cube), exchanging one plane of points with each neighbour per step.
// Every `every` steps the ranks hand pbvr their arrays; rank 0 writes frame_%05d.png.
//
//   mpirun -np 2 insitu_heat [--size N] [--steps S] [--every K] [--passes P] [--image W] [--out DIR]
//                            [--remesh] [--zero-copy]
//
// --remesh sets the whole mesh before every frame instead of updating the field only (to compare
// the cost of the two). --zero-copy lends pbvr the field array (FieldView::borrow: read in place)
// instead of having it copied. Rank 0 prints one line per frame: seconds of the update (or set)
// and of the render.
#include <mpi.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <pbvr/pbvr.hpp>

namespace {

struct Args {
  int size = 24, steps = 60, every = 20, passes = 32, image = 256;
  std::string out = ".";
  bool remesh = false, zeroCopy = false;
};

Args Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "insitu_heat: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--size") a.size = std::atoi(next());
    else if (k == "--steps") a.steps = std::atoi(next());
    else if (k == "--every") a.every = std::atoi(next());
    else if (k == "--passes") a.passes = std::atoi(next());
    else if (k == "--image") a.image = std::atoi(next());
    else if (k == "--out") a.out = next();
    else if (k == "--remesh") a.remesh = true;
    else if (k == "--zero-copy") a.zeroCopy = true;
    else {
      std::fprintf(stderr, "insitu_heat: unknown argument %s\n", k.c_str());
      std::exit(2);
    }
  }
  if (a.size < 3 || a.steps < 0 || a.every < 1 || a.passes < 1 || a.image < 8) {
    std::fprintf(stderr, "insitu_heat: need --size >= 3, --steps >= 0, --every >= 1, --passes >= 1, --image >= 8\n");
    std::exit(2);
  }
  return a;
}

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// This rank's slab: points with global x index in [p0, p1], cubes [p0, p1).
struct Slab {
  int n = 0, p0 = 0, p1 = 0;  // points per axis; first and last point plane
  int planes() const { return p1 - p0 + 1; }
  int64_t Point(int i, int j, int k) const { return (int64_t(i - p0) * n + j) * n + k; }
};

// The mesh arrays, owned by the simulation (pbvr only views them).
struct Mesh {
  std::vector<double> xyz;
  std::vector<int32_t> connectivity;
  std::vector<int64_t> offsets{0};
  std::vector<uint8_t> types;
  std::vector<uint64_t> ids;
};

// The 6 tetrahedra of a cube around its main diagonal (corner 0 to corner 6, VTK hex order).
constexpr int kCubeTets[6][4] = {{0, 1, 2, 6}, {0, 2, 3, 6}, {0, 3, 7, 6}, {0, 7, 4, 6}, {0, 4, 5, 6}, {0, 5, 1, 6}};
constexpr int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};

Mesh MakeMesh(const Slab& s) {
  Mesh m;
  const double h = 1.0 / (s.n - 1);
  for (int i = s.p0; i <= s.p1; ++i)
    for (int j = 0; j < s.n; ++j)
      for (int k = 0; k < s.n; ++k) m.xyz.insert(m.xyz.end(), {i * h, j * h, k * h});
  for (int i = s.p0; i < s.p1; ++i)
    for (int j = 0; j + 1 < s.n; ++j)
      for (int k = 0; k + 1 < s.n; ++k) {
        const uint64_t cube = (uint64_t(i) * (s.n - 1) + j) * (s.n - 1) + k;  // global: any split, same ids
        for (int t = 0; t < 6; ++t) {
          for (int v : kCubeTets[t]) {
            const int* c = kCorner[v];
            m.connectivity.push_back(int32_t(s.Point(i + c[0], j + c[1], k + c[2])));
          }
          m.offsets.push_back(int64_t(m.connectivity.size()));
          m.types.push_back(pbvr::cell::kTetra);
          m.ids.push_back(6 * cube + uint64_t(t));
        }
      }
  return m;
}

pbvr::MeshView ViewOf(const Mesh& m, const std::vector<float>& temperature, bool borrow) {
  pbvr::MeshView v;
  v.points = m.xyz.data();
  v.pointType = pbvr::ValueType::kFloat64;
  v.pointCount = int64_t(m.xyz.size() / 3);
  v.connectivity = m.connectivity.data();
  v.connectivityType = pbvr::IndexType::kInt32;
  v.connectivitySize = int64_t(m.connectivity.size());
  v.offsets = m.offsets.data();
  v.offsetType = pbvr::IndexType::kInt64;
  v.cellTypes = m.types.data();
  v.cellCount = int64_t(m.types.size());
  v.globalCellIds = m.ids.data();
  v.field.values = temperature.data();
  v.field.type = pbvr::ValueType::kFloat32;
  v.field.borrow = borrow;
  v.field.association = pbvr::Association::kPoint;
  v.field.tuples = v.pointCount;
  v.field.name = "temperature";
  return v;
}

// One explicit step of u_t = kappa lap(u) + q(x, t), u = 0 on the boundary. `u` holds the slab's
// planes plus one ghost plane on each side (index 0 and planes + 1).
void Step(const Slab& s, std::vector<double>& u, std::vector<double>& next, double t, double dt, double kappa) {
  const int n = s.n;
  const double h = 1.0 / (n - 1);
  const double cx = 0.5 + 0.3 * std::cos(t), cy = 0.5 + 0.3 * std::sin(t), cz = 0.5;
  auto at = [&](int li, int j, int k) -> double& { return u[(size_t(li) * n + j) * n + k]; };
  for (int li = 1; li <= s.planes(); ++li) {
    const int i = s.p0 + li - 1;
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        double& out = next[(size_t(li) * n + j) * n + k];
        if (i == 0 || i == n - 1 || j == 0 || j == n - 1 || k == 0 || k == n - 1) {
          out = 0;
          continue;
        }
        const double lap = (at(li - 1, j, k) + at(li + 1, j, k) + at(li, j - 1, k) + at(li, j + 1, k) +
                            at(li, j, k - 1) + at(li, j, k + 1) - 6 * at(li, j, k)) / (h * h);
        const double dx = i * h - cx, dy = j * h - cy, dz = k * h - cz;
        const double q = 3.0 * std::exp(-(dx * dx + dy * dy + dz * dz) / 0.01);
        out = at(li, j, k) + dt * (kappa * lap + q);
      }
  }
  std::swap(u, next);
}

// Ghost planes from the neighbours: my first owned plane is the left neighbour's last + 1, etc.
// Slabs share their boundary plane, so the ghost is the neighbour's plane next to the shared one.
void ExchangeGhosts(const Slab& s, std::vector<double>& u, int rank, int size, MPI_Comm comm) {
  const int plane = s.n * s.n, last = s.planes();
  const int left = rank > 0 ? rank - 1 : MPI_PROC_NULL, right = rank + 1 < size ? rank + 1 : MPI_PROC_NULL;
  // send my second plane left (it is the left neighbour's ghost beyond the shared plane), get my right ghost
  MPI_Sendrecv(&u[size_t(2) * plane], plane, MPI_DOUBLE, left, 0, &u[size_t(last + 1) * plane], plane, MPI_DOUBLE,
               right, 0, comm, MPI_STATUS_IGNORE);
  MPI_Sendrecv(&u[size_t(last - 1) * plane], plane, MPI_DOUBLE, right, 1, &u[0], plane, MPI_DOUBLE, left, 1, comm,
               MPI_STATUS_IGNORE);
}

pbvr::FrameSettings Frame(const Args& a) {
  pbvr::FrameSettings f;
  f.width = f.height = a.image;
  f.background = {0.05, 0.05, 0.08};
  pbvr::CameraSpec cam;
  cam.position = {2.4, -1.6, 1.9};
  cam.focalPoint = {0.5, 0.5, 0.5};
  cam.viewUp = {0, 0, 1};
  f.camera = cam;
  f.transferFunction.rgbPoints = {0.0, 0.23, 0.30, 0.75, 0.5, 0.87, 0.87, 0.87, 1.0, 0.71, 0.02, 0.15};
  f.transferFunction.points = {0.0, 0.0, 0.5, 0.0, 0.05, 0.0, 0.5, 0.0, 1.0, 0.9, 0.5, 0.0};
  f.transferFunction.range = std::array<double, 2>{0.0, 0.2};  // fixed over time: colours comparable
  f.transferFunction.unitDistance = 0.05;
  f.render.passes = a.passes;
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const Args a = Parse(argc, argv);
  Slab s;
  s.n = a.size;
  const int cubes = a.size - 1;
  s.p0 = cubes * rank / size;
  s.p1 = cubes * (rank + 1) / size;
  const Mesh mesh = MakeMesh(s);
  const size_t plane = size_t(s.n) * s.n;
  std::vector<double> u((s.planes() + 2) * plane, 0.0), next(u.size(), 0.0);
  std::vector<float> owned(size_t(s.planes()) * plane);  // the field pbvr sees: owned planes only
  const double h = 1.0 / (s.n - 1), kappa = 0.02, dt = 0.15 * h * h / kappa;

  int code = 0;
  try {
    pbvr::Renderer renderer(MPI_COMM_WORLD);
    const pbvr::FrameSettings frame = Frame(a);
    bool meshSet = false;
    for (int step = 0; step <= a.steps; ++step) {
      if (step % a.every == 0) {
        std::copy(u.begin() + plane, u.begin() + plane + owned.size(), owned.begin());
        const double t0 = Now();
        if (!meshSet || a.remesh) renderer.SetMesh(ViewOf(mesh, owned, a.zeroCopy));
        else renderer.UpdateField(ViewOf(mesh, owned, a.zeroCopy).field);
        meshSet = true;
        const double t1 = Now();
        const pbvr::Frame f = renderer.Render(frame);
        const double t2 = Now();
        if (rank == 0) {
          char name[64];
          std::snprintf(name, sizeof name, "/frame_%05d.png", step);
          pbvr::WriteImage(f.image, a.out + name);
          std::printf("step %d: %s %.4f s, render %.4f s, %llu particles, %s\n", step,
                      a.remesh || step == 0 ? "set mesh" : "update field", t1 - t0, t2 - t1,
                      (unsigned long long)f.timings.particles, (a.out + name).c_str());
          std::fflush(stdout);
        }
      }
      if (step == a.steps) break;
      ExchangeGhosts(s, u, rank, size, MPI_COMM_WORLD);
      Step(s, u, next, step * dt * 4.0, dt, kappa);
    }
  } catch (const pbvr::Error& e) {
    if (rank == 0 || !e.EveryRank()) std::fprintf(stderr, "insitu_heat: %s\n", e.what());
    code = 1;
  }
  MPI_Finalize();
  return code;
}

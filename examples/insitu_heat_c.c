/* In-situ rendering from C through pbvr's C API (pbvr/pbvr.h).
 *
 * Each rank owns a slab of an n^3 grid of hexahedra over the unit cube and a point field that
 * changes in time (a pulse travelling along a helix); every `every` steps it hands pbvr the new
 * values and rank 0 writes frame_%05d.png.
 *
 *   mpirun -np 2 insitu_heat_c [n] [steps] [every] [outdir]
 */
#include <math.h>
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>

#include <pbvr/pbvr.h>

#define CHECK(call)                                                        \
  do {                                                                     \
    if ((call) != PBVR_OK) {                                               \
      if (rank == 0) fprintf(stderr, "insitu_heat_c: %s\n", pbvr_last_error()); \
      MPI_Finalize();                                                      \
      return 1;                                                            \
    }                                                                      \
  } while (0)

static const char* kFrame =
    "{\"image\": {\"width\": 256, \"height\": 256, \"background\": [0.05, 0.05, 0.08]},"
    " \"camera\": {\"position\": [2.4, -1.6, 1.9], \"focal_point\": [0.5, 0.5, 0.5], \"view_up\": [0, 0, 1]},"
    " \"transfer_function\": {\"RGBPoints\": [0, 0.27, 0.0, 0.33, 0.5, 0.13, 0.57, 0.55, 1, 0.99, 0.91, 0.14],"
    "   \"Points\": [0, 0, 0.5, 0, 0.2, 0, 0.5, 0, 1, 0.9, 0.5, 0], \"range\": [0, 1], \"unit_distance\": 0.1},"
    " \"render\": {\"passes\": 32}}";

static void Pulse(const double* xyz, long np, double t, float* f) {
  const double cx = 0.5 + 0.3 * cos(t), cy = 0.5 + 0.3 * sin(t), cz = 0.2 + 0.6 * fmod(t / 6.283, 1.0);
  for (long p = 0; p < np; ++p) {
    const double dx = xyz[3 * p] - cx, dy = xyz[3 * p + 1] - cy, dz = xyz[3 * p + 2] - cz;
    f[p] = (float)exp(-(dx * dx + dy * dy + dz * dz) / 0.02);
  }
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int n = argc > 1 ? atoi(argv[1]) : 16, steps = argc > 2 ? atoi(argv[2]) : 40, every = argc > 3 ? atoi(argv[3]) : 20;
  const char* out = argc > 4 ? argv[4] : ".";
  if (n < 2 || steps < 0 || every < 1) {
    if (rank == 0) fprintf(stderr, "insitu_heat_c: usage: insitu_heat_c [n >= 2] [steps] [every >= 1] [outdir]\n");
    MPI_Finalize();
    return 2;
  }
  /* Slab: cells [i0, i1) along x, points [i0, i1]. */
  const int i0 = n * rank / size, i1 = n * (rank + 1) / size, planes = i1 - i0 + 1, m = n + 1;
  const long np = (long)planes * m * m, nc = (long)(i1 - i0) * n * n;
  double* xyz = malloc(sizeof(double) * 3 * (size_t)np);
  int64_t* conn = malloc(sizeof(int64_t) * 8 * (size_t)nc);
  int64_t* off = malloc(sizeof(int64_t) * (size_t)(nc + 1));
  uint8_t* types = malloc((size_t)nc + 1);
  uint64_t* ids = malloc(sizeof(uint64_t) * (size_t)nc + 1);
  float* field = malloc(sizeof(float) * (size_t)np);
  for (int i = 0; i < planes; ++i)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k) {
        double* x = &xyz[3 * (((long)i * m + j) * m + k)];
        x[0] = (double)(i0 + i) / n; x[1] = (double)j / n; x[2] = (double)k / n;
      }
  long c = 0;
  off[0] = 0;
  for (int i = 0; i < i1 - i0; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k, ++c) {
        const int corner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
        for (int v = 0; v < 8; ++v)
          conn[8 * c + v] = ((long)(i + corner[v][0]) * m + j + corner[v][1]) * m + k + corner[v][2];
        off[c + 1] = 8 * (c + 1);
        types[c] = 12; /* VTK_HEXAHEDRON */
        ids[c] = ((uint64_t)(i0 + i) * n + j) * n + k;
      }
  pbvr_mesh_view view = pbvr_mesh_view_default();
  view.points = xyz;
  view.point_count = np;
  view.connectivity = conn;
  view.connectivity_size = 8 * nc;
  view.offsets = off;
  view.cell_types = types;
  view.cell_count = nc;
  view.global_cell_ids = ids;
  view.field.values = field;
  view.field.type = PBVR_FLOAT32;
  view.field.tuples = np;
  view.field.name = "pulse";

  pbvr_renderer* r;
  CHECK(pbvr_create(MPI_COMM_WORLD, NULL, &r));
  for (int step = 0; step <= steps; step += every) {
    Pulse(xyz, np, 0.15 * step, field);
    if (step == 0) CHECK(pbvr_set_mesh(r, &view));
    else CHECK(pbvr_update_field(r, field));
    pbvr_image* img;
    CHECK(pbvr_render(r, kFrame, &img));
    if (rank == 0) {
      char path[4096];
      snprintf(path, sizeof path, "%s/frame_%05d.png", out, step);
      CHECK(pbvr_image_write(img, path));
      printf("step %d: %s\n", step, path);
    }
    pbvr_image_free(img);
  }
  pbvr_destroy(r);
  free(xyz); free(conn); free(off); free(types); free(ids); free(field);
  MPI_Finalize();
  return 0;
}

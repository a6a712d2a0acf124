/* pbvr's C API, for C and Fortran codes (see fortran/pbvr.f90): opaque handles, int error codes
 * (PBVR_OK or one of PBVR_ERROR_*; the same as the command line's exit codes) and a message
 * getter. Every function taking a pbvr_renderer is collective over the renderer's communicator
 * and fails on every rank alike. The C++ API (pbvr/pbvr.hpp) documents the semantics.
 *
 *   pbvr_renderer* r;
 *   if (pbvr_create(MPI_COMM_WORLD, NULL, &r) != PBVR_OK) fprintf(stderr, "%s\n", pbvr_last_error());
 *   pbvr_set_mesh(r, &view);
 *   pbvr_update_field(r, new_values);
 *   pbvr_image* img;
 *   pbvr_render(r, "{\"transfer_function\": {...}, \"image\": {\"width\": 256, \"height\": 256}}", &img);
 *   if (rank == 0) pbvr_image_write(img, "frame.png");
 *   pbvr_image_free(img);
 *   pbvr_destroy(r);
 */
#ifndef PBVR_PBVR_H
#define PBVR_PBVR_H

#include <mpi.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct pbvr_renderer pbvr_renderer;
typedef struct pbvr_image pbvr_image;

enum {
  PBVR_OK = 0,
  PBVR_ERROR_INTERNAL = 1, /* a bug or out of memory */
  PBVR_ERROR_USAGE = 2,    /* bad options or frame JSON, bad call */
  PBVR_ERROR_DATA = 3,     /* bad mesh view or mesh file: sizes, point ids, cell types, NaN/Inf */
  PBVR_ERROR_DEVICE = 4    /* no OpenCL device, or its compiler rejects the kernels */
};

enum { PBVR_FLOAT32 = 0, PBVR_FLOAT64 = 1 };  /* value types */
enum { PBVR_INT32 = 0, PBVR_INT64 = 1 };      /* index types */
enum { PBVR_POINT_DATA = 0, PBVR_CELL_DATA = 1 };
#define PBVR_MAGNITUDE (-1)                  /* pbvr_field_view.component: the Euclidean norm */

/* A field: `tuples` tuples of `components` interleaved values, one per point or cell. */
typedef struct pbvr_field_view {
  const void* values;
  int type;          /* PBVR_FLOAT32 or PBVR_FLOAT64 */
  int association;   /* PBVR_POINT_DATA or PBVR_CELL_DATA */
  int64_t tuples;
  int components;
  int component;     /* 0 .. components-1, or PBVR_MAGNITUDE */
  const char* name;  /* for messages; may be NULL */
  int borrow;        /* 1: zero-copy, read in place until the next set_mesh/update_field (pbvr.hpp, FieldView::borrow) */
} pbvr_field_view;

/* One rank's partition over the caller's arrays (not copied into the handle: the arrays need to
 * live only during pbvr_set_mesh). Cell types are VTK codes: 10 tetra, 11 voxel, 12 hexahedron,
 * 13 wedge, 14 pyramid, 24 quadratic tetra, 25 quadratic hexahedron, 29 triquadratic hexahedron. */
typedef struct pbvr_mesh_view {
  const void* points;   /* x y z per point */
  int point_type;       /* PBVR_FLOAT32 or PBVR_FLOAT64 */
  int64_t point_count;
  const void* connectivity;
  int connectivity_type; /* PBVR_INT32 or PBVR_INT64 */
  int64_t connectivity_size;
  const void* offsets;   /* cell_count + 1 entries, offsets[0] = 0 */
  int offset_type;       /* PBVR_INT32 or PBVR_INT64 */
  const uint8_t* cell_types;
  int64_t cell_count;
  const uint64_t* global_cell_ids; /* optional (NULL): unique over all ranks */
  const uint8_t* ghost_cells;      /* optional (NULL): VTK ghost flags; bit 1 = duplicate, skipped */
  pbvr_field_view field;
} pbvr_mesh_view;

/* Zero-initialised view defaults (float64 points and values, int64 indices, point data). */
pbvr_mesh_view pbvr_mesh_view_default(void);

/* options_json (NULL or "" for the defaults): {"device": {"platform": "NAME"},
 * "compositor": "reduce-scatter"|"reduce", "batch_memory_mb": N, "progress": true|false}. */
int pbvr_create(MPI_Comm comm, const char* options_json, pbvr_renderer** out);
/* The same on the caller's OpenCL context and device (cl_context, cl_device_id; retained). */
int pbvr_create_on_device(MPI_Comm comm, const char* options_json, void* cl_context, void* cl_device,
                          pbvr_renderer** out);
/* For Fortran: the communicator as a Fortran handle (MPI_Comm_f2c). */
int pbvr_create_f(MPI_Fint comm, const char* options_json, pbvr_renderer** out);
void pbvr_destroy(pbvr_renderer* renderer);

int pbvr_set_mesh(pbvr_renderer* renderer, const pbvr_mesh_view* mesh);
/* A mesh file (.vtu .pvtu .vtk .e .exo .ex2); component: NULL or "" (1-component array),
 * "magnitude" or "0", "1", ... */
int pbvr_read_mesh(pbvr_renderer* renderer, const char* path, const char* field, const char* component);
/* The time steps of a series (.pvd, Exodus, a file pattern such as "out_%04d.pvtu"; other
 * files: 1): *count, and their time values into times[0 .. min(*count, capacity)) (times may be
 * NULL). Not collective. */
int pbvr_time_steps(const char* path, double* times, size_t capacity, size_t* count);
/* Time step `step` of `path` (C++: Renderer::ReadTimeStep): only the field is read where the
 * geometry is that of the step read last; *field_only (may be NULL) says so. */
int pbvr_read_time_step(pbvr_renderer* renderer, const char* path, size_t step, const char* field,
                        const char* component, int* field_only);
/* New values of the field given to pbvr_set_mesh, in the same layout (type, association, tuples,
 * components). */
int pbvr_update_field(pbvr_renderer* renderer, const void* values);
/* As pbvr_set_mesh and pbvr_read_mesh, with the colour from a second array (the scene's
 * "color_field"; pbvr.hpp, MeshView::colorField); pbvr_update_field changes the opacity field only. */
int pbvr_set_mesh_colored(pbvr_renderer* renderer, const pbvr_mesh_view* mesh, const pbvr_field_view* color_field);
int pbvr_read_mesh_colored(pbvr_renderer* renderer, const char* path, const char* field, const char* component,
                           const char* color_field, const char* color_component);

/* frame_json: the scene file's "camera", "transfer_function" (required), "image", "render" keys
 * (docs/scene.md). *out is set on every rank; its pixels are on rank 0 (0 x 0 elsewhere). */
int pbvr_render(pbvr_renderer* renderer, const char* frame_json, pbvr_image** out);

/* .png, .tif or .exr by the extension. Call on rank 0. */
int pbvr_image_write(const pbvr_image* image, const char* path);
/* Width, height and the float RGBA pixels (4 per pixel, row 0 at the top, A = coverage), valid
 * until pbvr_image_free. Any pointer may be NULL. */
int pbvr_image_pixels(const pbvr_image* image, int* width, int* height, const float** rgba);
/* The frame's timings as JSON (the command line's --timings), valid until pbvr_image_free. */
const char* pbvr_image_timings(const pbvr_image* image);
void pbvr_image_free(pbvr_image* image);

/* The message of the last failed call on this thread ("" when none failed). */
const char* pbvr_last_error(void);
/* The library version, "major.minor.patch". */
const char* pbvr_version(void);

#ifdef __cplusplus
}
#endif
#endif

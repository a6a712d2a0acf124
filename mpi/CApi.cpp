// The C API (include/pbvr/pbvr.h) over pbvr::Renderer: every call catches what the C++ API throws
// and returns its code, keeping the message for pbvr_last_error.
#include <algorithm>
#include <exception>
#include <memory>
#include <new>
#include <string>

#include <nlohmann/json.hpp>

#include "mpi/CollectiveErrors.h"
#include "pbvr/pbvr.h"
#include "pbvr/pbvr.hpp"

struct pbvr_renderer {
  MPI_Comm comm;
  pbvr::Renderer renderer;
  pbvr::FieldView field;  // the layout of the field given to pbvr_set_mesh (values not kept)
  bool hasView = false;
};

struct pbvr_image {
  pbvr::Frame frame;
};

namespace {

thread_local std::string lastError;

template <typename F>
int Guard(F&& f) {
  try {
    f();
    lastError.clear();
    return PBVR_OK;
  } catch (const std::bad_alloc&) {
    lastError = "out of memory";
    return PBVR_ERROR_INTERNAL;
  } catch (const std::exception& e) {
    lastError = e.what();
    return pbvr::ExitCodeOf(e);
  }
}

pbvr::RendererOptions ParseOptions(const char* text) {
  pbvr::RendererOptions o;
  if (!text || !*text) return o;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw pbvr::UsageError(std::string("options: invalid JSON: ") + e.what());
  }
  if (!j.is_object()) throw pbvr::UsageError("options: must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const nlohmann::json& v = it.value();
    if (k == "device") {
      if (!v.is_object()) throw pbvr::UsageError("options: device: must be an object");
      for (auto d = v.begin(); d != v.end(); ++d) {
        if (d.key() != "platform" || !d.value().is_string())
          throw pbvr::UsageError("options: device." + d.key() + ": unknown key (device takes \"platform\": NAME)");
        o.device.platform = d.value().get<std::string>();
      }
    } else if (k == "compositor" && v.is_string()) {
      o.compositor = v.get<std::string>();
    } else if (k == "batch_memory_mb" && v.is_number() && v.get<double>() >= 0) {
      o.batchMemoryMB = v.get<double>();
    } else if (k == "progress" && v.is_boolean()) {
      o.progress = v.get<bool>();
    } else {
      throw pbvr::UsageError("options: " + k + ": unknown key or bad value (keys: device, compositor, "
                             "batch_memory_mb, progress)");
    }
  }
  return o;
}

pbvr::FieldView FieldOf(const pbvr_field_view& f) {
  pbvr::FieldView v;
  v.values = f.values;
  if (f.type != PBVR_FLOAT32 && f.type != PBVR_FLOAT64) throw pbvr::UsageError("field: type must be PBVR_FLOAT32 or PBVR_FLOAT64");
  if (f.association != PBVR_POINT_DATA && f.association != PBVR_CELL_DATA)
    throw pbvr::UsageError("field: association must be PBVR_POINT_DATA or PBVR_CELL_DATA");
  v.type = f.type == PBVR_FLOAT32 ? pbvr::ValueType::kFloat32 : pbvr::ValueType::kFloat64;
  v.association = f.association == PBVR_CELL_DATA ? pbvr::Association::kCell : pbvr::Association::kPoint;
  v.tuples = f.tuples;
  v.components = f.components;
  v.component = f.component;
  if (f.name) v.name = f.name;
  v.borrow = f.borrow != 0;
  return v;
}

pbvr::IndexType IndexOf(int t, const char* what) {
  if (t != PBVR_INT32 && t != PBVR_INT64) throw pbvr::UsageError(std::string(what) + ": must be PBVR_INT32 or PBVR_INT64");
  return t == PBVR_INT32 ? pbvr::IndexType::kInt32 : pbvr::IndexType::kInt64;
}

int Create(MPI_Comm comm, const char* options, void* context, void* device, pbvr_renderer** out) {
  if (out) *out = nullptr;
  return Guard([&] {
    if (!out) throw pbvr::UsageError("pbvr_create: out is NULL");
    pbvr::RendererOptions o;
    // Bad options fail on every rank alike (each parses the same text).
    pbvr::RunAgreed(comm, [&] { o = ParseOptions(options); });
    o.device.context = static_cast<_cl_context*>(context);
    o.device.device = static_cast<_cl_device_id*>(device);
    *out = new pbvr_renderer{comm, pbvr::Renderer(comm, o), {}, false};
  });
}

}  // namespace

extern "C" {

pbvr_mesh_view pbvr_mesh_view_default(void) {
  pbvr_mesh_view v{};
  v.point_type = PBVR_FLOAT64;
  v.connectivity_type = PBVR_INT64;
  v.offset_type = PBVR_INT64;
  v.field.type = PBVR_FLOAT64;
  v.field.association = PBVR_POINT_DATA;
  v.field.components = 1;
  return v;
}

int pbvr_create(MPI_Comm comm, const char* options_json, pbvr_renderer** out) {
  return Create(comm, options_json, nullptr, nullptr, out);
}

int pbvr_create_on_device(MPI_Comm comm, const char* options_json, void* cl_context, void* cl_device,
                          pbvr_renderer** out) {
  return Create(comm, options_json, cl_context, cl_device, out);
}

int pbvr_create_f(MPI_Fint comm, const char* options_json, pbvr_renderer** out) {
  return Create(MPI_Comm_f2c(comm), options_json, nullptr, nullptr, out);
}

void pbvr_destroy(pbvr_renderer* renderer) { delete renderer; }

int pbvr_set_mesh(pbvr_renderer* r, const pbvr_mesh_view* m) { return pbvr_set_mesh_colored(r, m, nullptr); }

int pbvr_set_mesh_colored(pbvr_renderer* r, const pbvr_mesh_view* m, const pbvr_field_view* color_field) {
  return Guard([&] {
    if (!r || !m) throw pbvr::UsageError("pbvr_set_mesh: renderer or mesh is NULL");
    pbvr::MeshView v;
    v.points = m->points;
    if (m->point_type != PBVR_FLOAT32 && m->point_type != PBVR_FLOAT64)
      throw pbvr::UsageError("mesh: point_type must be PBVR_FLOAT32 or PBVR_FLOAT64");
    v.pointType = m->point_type == PBVR_FLOAT32 ? pbvr::ValueType::kFloat32 : pbvr::ValueType::kFloat64;
    v.pointCount = m->point_count;
    v.connectivity = m->connectivity;
    v.connectivityType = IndexOf(m->connectivity_type, "mesh: connectivity_type");
    v.connectivitySize = m->connectivity_size;
    v.offsets = m->offsets;
    v.offsetType = IndexOf(m->offset_type, "mesh: offset_type");
    v.cellTypes = m->cell_types;
    v.cellCount = m->cell_count;
    v.globalCellIds = m->global_cell_ids;
    v.ghostCells = m->ghost_cells;
    v.field = FieldOf(m->field);
    if (color_field) v.colorField = FieldOf(*color_field);
    r->hasView = false;
    r->renderer.SetMesh(v);
    r->field = v.field;
    r->field.values = nullptr;
    r->hasView = true;
  });
}

int pbvr_read_mesh(pbvr_renderer* r, const char* path, const char* field, const char* component) {
  return Guard([&] {
    if (!r || !path || !field) throw pbvr::UsageError("pbvr_read_mesh: renderer, path or field is NULL");
    r->hasView = false;
    r->renderer.ReadMesh(path, {field, component ? component : ""});
  });
}

int pbvr_time_steps(const char* path, double* times, size_t capacity, size_t* count) {
  return Guard([&] {
    if (!path || !count) throw pbvr::UsageError("pbvr_time_steps: path or count is NULL");
    const std::vector<double> t = pbvr::TimeSteps(path);
    *count = t.size();
    if (times) std::copy(t.begin(), t.begin() + std::min(capacity, t.size()), times);
  });
}

int pbvr_read_time_step(pbvr_renderer* r, const char* path, size_t step, const char* field, const char* component,
                        int* field_only) {
  return Guard([&] {
    if (!r || !path || !field) throw pbvr::UsageError("pbvr_read_time_step: renderer, path or field is NULL");
    r->hasView = false;
    const pbvr::StepRead read = r->renderer.ReadTimeStep(path, step, {field, component ? component : ""});
    if (field_only) *field_only = read.fieldOnly ? 1 : 0;
  });
}

int pbvr_read_mesh_colored(pbvr_renderer* r, const char* path, const char* field, const char* component,
                           const char* color_field, const char* color_component) {
  return Guard([&] {
    if (!r || !path || !field || !color_field)
      throw pbvr::UsageError("pbvr_read_mesh_colored: renderer, path, field or color_field is NULL");
    r->hasView = false;
    pbvr::FieldRequest request(field, component ? component : "");
    request.colorName = color_field;
    request.colorComponent = color_component ? color_component : "";
    r->renderer.ReadMesh(path, request);
  });
}

int pbvr_update_field(pbvr_renderer* r, const void* values) {
  return Guard([&] {
    if (!r) throw pbvr::UsageError("pbvr_update_field: renderer is NULL");
    pbvr::FieldView f = r->field;
    f.values = values;
    r->renderer.UpdateField(f);  // collective: a renderer without a view fails on every rank
  });
}

int pbvr_render(pbvr_renderer* r, const char* frame_json, pbvr_image** out) {
  if (out) *out = nullptr;
  return Guard([&] {
    if (!r || !frame_json || !out) throw pbvr::UsageError("pbvr_render: renderer, frame_json or out is NULL");
    pbvr::FrameSettings settings;
    pbvr::RunAgreed(r->comm, [&] { settings = pbvr::ParseFrameSettings(frame_json, "."); });
    auto image = std::make_unique<pbvr_image>();
    image->frame = r->renderer.Render(settings);
    *out = image.release();
  });
}

int pbvr_image_write(const pbvr_image* image, const char* path) {
  return Guard([&] {
    if (!image || !path) throw pbvr::UsageError("pbvr_image_write: image or path is NULL");
    if (image->frame.image.Empty()) throw pbvr::UsageError("pbvr_image_write: the image has no pixels on this rank (write on rank 0)");
    pbvr::WriteImage(image->frame.image, path);
  });
}

int pbvr_image_pixels(const pbvr_image* image, int* width, int* height, const float** rgba) {
  return Guard([&] {
    if (!image) throw pbvr::UsageError("pbvr_image_pixels: image is NULL");
    if (width) *width = image->frame.image.width;
    if (height) *height = image->frame.image.height;
    if (rgba) *rgba = image->frame.image.rgba.empty() ? nullptr : image->frame.image.rgba.data();
  });
}

const char* pbvr_image_timings(const pbvr_image* image) { return image ? image->frame.timings.json.c_str() : ""; }

void pbvr_image_free(pbvr_image* image) { delete image; }

const char* pbvr_last_error(void) { return lastError.c_str(); }

const char* pbvr_version(void) { return pbvr::Version(); }

}  // extern "C"

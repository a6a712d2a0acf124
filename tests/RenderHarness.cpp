#include "tests/RenderHarness.h"

#include "tests/StatTest.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#ifndef MPIEXEC_EXECUTABLE
#define MPIEXEC_EXECUTABLE "/usr/bin/mpiexec"
#endif
#include <stdexcept>
#include <thread>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

extern char** environ;

namespace pbvr::test {

namespace {

std::string SlurpFd(int fd) {
  std::string s;
  lseek(fd, 0, SEEK_SET);
  char buf[65536];
  for (;;) {
    ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) break;
    s.append(buf, static_cast<size_t>(n));
  }
  return s;
}

int TempFile(const char* tag) {
  std::string tmpl = std::string("/tmp/pbvr_e2e_") + tag + "_XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  int fd = mkstemp(name.data());
  if (fd < 0) throw std::runtime_error("mkstemp failed");
  unlink(name.data());
  return fd;
}

double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 Normalised(const Vec3& a) {
  double n = std::sqrt(Dot(a, a));
  return {a[0] / n, a[1] / n, a[2] / n};
}

// Piecewise-linear interpolation of column `col` of a table with `stride` numbers per point, with
// the x span [x0, xn] mapped onto [lo, hi]; clamped outside.
double Interp(const std::vector<double>& tab, size_t stride, size_t col, double s, double lo, double hi) {
  const size_t n = tab.size() / stride;
  if (n == 0) throw std::runtime_error("empty transfer-function table");
  const double x0 = tab[0], xn = tab[(n - 1) * stride];
  auto X = [&](size_t k) {
    double x = tab[k * stride];
    return xn > x0 ? lo + (x - x0) / (xn - x0) * (hi - lo) : lo;
  };
  if (n == 1 || s <= X(0)) return tab[col];
  if (s >= X(n - 1)) return tab[(n - 1) * stride + col];
  for (size_t k = 0; k + 1 < n; ++k) {
    double a = X(k), b = X(k + 1);
    if (s <= b) {
      double w = b > a ? (s - a) / (b - a) : 1.0;
      return (1 - w) * tab[k * stride + col] + w * tab[(k + 1) * stride + col];
    }
  }
  return tab[(n - 1) * stride + col];
}

}  // namespace

// Open MPI's session directory for this test process's children: singletons of concurrent test
// processes (ctest -j) sharing /tmp/ompi.HOST.UID race on creating and removing it ("A call to
// mkdir was unable to create the desired directory", orte_init failed). One per process, removed
// at exit; an orte_tmpdir_base set by the caller wins.
static const char* SessionDirBase() {
  static char path[] = "/tmp/pbvr-ompi-XXXXXX";  // no destructor: still there for the atexit handler
  static const bool made = [] {
    if (!mkdtemp(path)) return false;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    });
    return true;
  }();
  return made ? path : "/tmp";
}

// ---------------------------------------------------------------------------------------------
RunResult RunPbvr(const std::vector<std::string>& args,
                  const std::vector<std::pair<std::string, std::string>>& env, const std::string& cwd,
                  int timeoutS, const std::string& stdinPath) {
  RunResult r;
  std::vector<std::string> argv{PBVR_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  for (const auto& a : argv) r.command += (r.command.empty() ? "" : " ") + a;

  std::map<std::string, std::string> envMap;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    auto eq = kv.find('=');
    if (eq != std::string::npos) envMap[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  // Needed when run as root / on 2 cores; harmless otherwise.
  envMap.try_emplace("OMPI_ALLOW_RUN_AS_ROOT", "1");
  envMap.try_emplace("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
  envMap.try_emplace("OMPI_MCA_ess_singleton_isolated", "1");  // singleton without orted: starts faster
  envMap.try_emplace("OMPI_MCA_orte_tmpdir_base", SessionDirBase());
  for (const auto& [k, v] : env) {
    envMap[k] = v;
    r.command = k + "=" + v + " " + r.command;
  }
  std::vector<std::string> envStr;
  for (const auto& [k, v] : envMap) envStr.push_back(k + "=" + v);
  std::vector<char*> envp, av;
  for (auto& s : envStr) envp.push_back(s.data());
  envp.push_back(nullptr);
  for (auto& s : argv) av.push_back(s.data());
  av.push_back(nullptr);

  int outFd = TempFile("out"), errFd = TempFile("err");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, outFd, 1);
  posix_spawn_file_actions_adddup2(&fa, errFd, 2);
  posix_spawn_file_actions_addopen(&fa, 0, stdinPath.c_str(), O_RDONLY, 0);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&fa, cwd.c_str());
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);  // own group: a timeout kills its children too
  posix_spawnattr_setpgroup(&attr, 0);
  pid_t pid = -1;
  int rc = posix_spawn(&pid, av[0], &fa, &attr, av.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    r.err = std::string("posix_spawn failed: ") + std::strerror(rc);
    close(outFd);
    close(errFd);
    return r;
  }
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeoutS);
  int status = 0;
  bool timedOut = false;
  for (;;) {
    pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      timedOut = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.out = SlurpFd(outFd);
  r.err = SlurpFd(errFd);
  close(outFd);
  close(errFd);
  if (timedOut)
    r.exitCode = 124;
  else if (WIFEXITED(status))
    r.exitCode = WEXITSTATUS(status);
  else if (WIFSIGNALED(status))
    r.exitCode = 128 + WTERMSIG(status);
  return r;
}

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

RunResult RunMpiBinary(const std::string& binary, const std::string& dir, int ranks, const std::vector<std::string>& args,
                       const std::string& stdinPath, const std::string& extraEnv, int timeoutS) {
  static int counter = 0;
  const std::string tag = dir + "/mpirun" + std::to_string(counter++);
  RunResult r;
  std::ostringstream cmd;  // (not "literal" + std::string: GCC 12 warns falsely, -Wrestrict)
  cmd << "timeout -k 10 " << timeoutS << " " << MPIEXEC_EXECUTABLE << " -n " << ranks
      << " --bind-to none --oversubscribe " << Quote(binary);
  for (const std::string& a : args) cmd << " " << Quote(a);
  r.command = cmd.str();
  const std::string env =
      "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
      "POCL_MAX_PTHREAD_COUNT=1 OMPI_MCA_orte_tmpdir_base=" +
      Quote(std::getenv("OMPI_MCA_orte_tmpdir_base") ? std::getenv("OMPI_MCA_orte_tmpdir_base") : SessionDirBase()) +
      " " +
      extraEnv + " ";
  const int status = std::system((env + r.command + " <" + Quote(stdinPath) + " >" + tag + ".out 2>" + tag + ".err").c_str());
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = ReadBytes(tag + ".out");
  r.err = ReadBytes(tag + ".err");
  return r;
}

bool IsOneLine(const std::string& err) {
  std::string s = err;
  if (!s.empty() && s.back() == '\n') s.pop_back();
  if (s.empty()) return false;
  return s.find('\n') == std::string::npos;
}

void ExpectError(const RunResult& r, int code, const std::vector<std::string>& mention) {
  ::testing::Test::RecordProperty("stderr", r.err);
  EXPECT_EQ(r.exitCode, code) << r.command << "\nstderr: " << r.err;
  EXPECT_TRUE(IsOneLine(r.err)) << r.command << "\nstderr is not exactly one line:\n<<<" << r.err << ">>>";
  for (const auto& m : mention)
    EXPECT_NE(r.err.find(m), std::string::npos) << r.command << "\nstderr does not mention '" << m << "': " << r.err;
}

void WriteJson(const nlohmann::json& scene, const std::string& path) { WriteText(path, scene.dump(2) + "\n"); }

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + path);
}

std::string ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

bool FileExists(const std::string& path) { return std::filesystem::exists(path); }

RunResult RenderScene(const std::string& dir, const nlohmann::json& scene, const std::string& out,
                      const std::vector<std::string>& extra,
                      const std::vector<std::pair<std::string, std::string>>& env) {
  const std::string scenePath = dir + "/scene.json";
  WriteJson(scene, scenePath);
  std::vector<std::string> args{"render", scenePath, "-o", dir + "/" + out};
  args.insert(args.end(), extra.begin(), extra.end());
  return RunPbvr(args, env);
}

// ---------------------------------------------------------------------------------------------
Image ReadImage(const std::string& path, bool native) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw std::runtime_error("cannot open image " + path + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.nchannels;
  img.format = spec.format.c_str();
  const size_t n = static_cast<size_t>(img.width) * img.height * img.channels;
  img.px.resize(n);
  bool ok = false;
  if (native && spec.format == OIIO::TypeDesc::UINT8) {
    std::vector<unsigned char> b(n);
    ok = in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::UINT8, b.data());
    std::copy(b.begin(), b.end(), img.px.begin());
  } else if (native && spec.format == OIIO::TypeDesc::UINT16) {
    std::vector<unsigned short> b(n);
    ok = in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::UINT16, b.data());
    std::copy(b.begin(), b.end(), img.px.begin());
  } else {
    std::vector<float> b(n);
    ok = in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::FLOAT, b.data());
    std::copy(b.begin(), b.end(), img.px.begin());
  }
  if (!ok) throw std::runtime_error("cannot read image " + path + ": " + in->geterror());
  in->close();
  return img;
}

// ---------------------------------------------------------------------------------------------
nlohmann::json StandardScene(const std::string& mesh, int width, int height, const CameraModel& cam) {
  return {{"mesh", mesh},
          {"field", "f"},
          {"image", {{"width", width}, {"height", height}, {"background", {0.1, 0.2, 0.3}}}},
          {"camera", cam.ToJson()},
          {"transfer_function",
           {{"RGBPoints", {0, 0, 0, 1, 0.5, 1, 1, 1, 1, 1, 0, 0}},
            {"Points", {0, 0.1, 0.5, 0, 1, 0.7, 0.5, 0}},
            {"unit_distance", 0.5}}},
          {"render", {{"passes", 4}, {"seed", int(TestSeed(42) & 0x7FFFFFFFu)}}}};  // $PBVR_TEST_SEED
}

nlohmann::json FieldScene(const std::string& mesh, int width, int height, const std::array<double, 3>& background,
                          const CameraModel& cam, const TfModel& tf, int passes, int seed) {
  return {{"mesh", mesh},
          {"field", "f"},
          {"image", {{"width", width}, {"height", height}, {"background", background}}},
          {"camera", cam.ToJson()},
          {"transfer_function", tf.ToJson()},
          {"render", {{"passes", passes}, {"seed", int(TestSeed(uint32_t(seed)) & 0x7FFFFFFFu)},  // $PBVR_TEST_SEED
                      {"opacity", "passes"}}}};
}

nlohmann::json CameraModel::ToJson() const {
  return {{"position", position},     {"focal_point", focalPoint},   {"view_up", viewUp},
          {"view_angle", viewAngle},  {"parallel_projection", parallel}, {"parallel_scale", parallelScale}};
}

Ray PixelRay(const CameraModel& cam, int W, int H, double i, double j) {
  const Vec3 d = Normalised({cam.focalPoint[0] - cam.position[0], cam.focalPoint[1] - cam.position[1],
                             cam.focalPoint[2] - cam.position[2]});
  const Vec3 right = Normalised(Cross(d, cam.viewUp));
  const Vec3 up = Cross(right, d);
  const double u = (i + 0.5 - W / 2.0) / (H / 2.0), v = (H / 2.0 - (j + 0.5)) / (H / 2.0);
  Ray r;
  if (cam.parallel) {
    const double a = u * cam.parallelScale, b = v * cam.parallelScale;
    for (int k = 0; k < 3; ++k) r.origin[k] = cam.position[k] + a * right[k] + b * up[k];
    r.dir = d;
  } else {
    const double t = std::tan(cam.viewAngle * M_PI / 360.0);
    const double a = u * t, b = v * t;
    r.origin = cam.position;
    r.dir = Normalised({d[0] + a * right[0] + b * up[0], d[1] + a * right[1] + b * up[1],
                        d[2] + a * right[2] + b * up[2]});
  }
  return r;
}

bool IntersectBox(const Ray& ray, const Vec3& lo, const Vec3& hi, double& t0, double& t1) {
  t0 = 0;
  t1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (std::abs(ray.dir[k]) < 1e-300) {
      if (ray.origin[k] < lo[k] || ray.origin[k] > hi[k]) return false;
      continue;
    }
    double a = (lo[k] - ray.origin[k]) / ray.dir[k], b = (hi[k] - ray.origin[k]) / ray.dir[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t1 > t0;
}

// ---------------------------------------------------------------------------------------------
double TfModel::Alpha(double s) const { return Interp(points, 4, 1, s, range[0], range[1]); }

double TfModel::Tau(double s) const {
  const double a = std::clamp(Alpha(s), 0.0, 1.0);
  if (attenuation) return a / unitDistance;
  return -std::log1p(-a) / unitDistance;
}

std::array<double, 3> TfModel::Colour(double s) const {
  return {Interp(rgbPoints, 4, 1, s, range[0], range[1]), Interp(rgbPoints, 4, 2, s, range[0], range[1]),
          Interp(rgbPoints, 4, 3, s, range[0], range[1])};
}

nlohmann::json TfModel::ToJson() const {
  nlohmann::json j = {{"RGBPoints", rgbPoints}, {"Points", points}, {"unit_distance", unitDistance}};
  if (writeRange) j["range"] = range;
  if (attenuation) j["opacity_semantics"] = "attenuation";
  return j;
}

TfModel TfModel::Constant(std::array<double, 3> c, double alpha, double d, std::array<double, 2> range) {
  TfModel tf;
  tf.rgbPoints = {0, c[0], c[1], c[2], 1, c[0], c[1], c[2]};
  tf.points = {0, alpha, 0.5, 0.0, 1, alpha, 0.5, 0.0};
  tf.range = range;
  tf.unitDistance = d;
  return tf;
}

Rgba ExpectedPixel(const Ray& ray, double t0, double t1, const std::function<double(const Vec3&)>& field,
                   const TfModel& tf, const std::array<double, 3>& bg, int steps,
                   const std::function<double(double)>& tauFn) {
  Rgba acc{0, 0, 0, 0};
  double T = 1.0;
  const double dt = (t1 - t0) / steps;
  for (int k = 0; k < steps; ++k) {
    const double t = t0 + (k + 0.5) * dt;
    const Vec3 x{ray.origin[0] + t * ray.dir[0], ray.origin[1] + t * ray.dir[1], ray.origin[2] + t * ray.dir[2]};
    const double s = field(x);
    const double tau = tauFn ? tauFn(s) : tf.Tau(s);
    const double w = T * -std::expm1(-tau * dt);
    const auto c = tf.Colour(s);
    for (int ch = 0; ch < 3; ++ch) acc[ch] += w * c[ch];
    T *= std::exp(-tau * dt);
  }
  for (int ch = 0; ch < 3; ++ch) acc[ch] += T * bg[ch];
  acc[3] = 1 - T;
  return acc;
}

Rgba HomogeneousPixel(double tau, double length, const std::array<double, 3>& c,
                      const std::array<double, 3>& bg) {
  const double T = std::exp(-tau * length);
  return {c[0] * (1 - T) + bg[0] * T, c[1] * (1 - T) + bg[1] * T, c[2] * (1 - T) + bg[2] * T, 1 - T};
}

std::vector<int> InteriorPixels(const CameraModel& cam, int W, int H, const Vec3& lo, const Vec3& hi,
                                int margin) {
  std::vector<char> hit(static_cast<size_t>(W) * H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double t0, t1;
      hit[static_cast<size_t>(y) * W + x] = IntersectBox(PixelRay(cam, W, H, x, y), lo, hi, t0, t1);
    }
  std::vector<int> out;
  for (int y = margin; y < H - margin; ++y)
    for (int x = margin; x < W - margin; ++x) {
      bool all = true;
      for (int dy = -margin; dy <= margin && all; ++dy)
        for (int dx = -margin; dx <= margin && all; ++dx) all = hit[static_cast<size_t>(y + dy) * W + x + dx];
      if (all) out.push_back(y * W + x);
    }
  return out;
}

// ---------------------------------------------------------------------------------------------
MeanSe Summarize(const std::vector<double>& v) {
  MeanSe s;
  s.n = v.size();
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / v.size();
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / (v.size() - 1)) : 0;
  s.se = s.sd / std::sqrt(static_cast<double>(v.size()));
  return s;
}

MeanSe ResidualStats(const Image& img, const std::vector<Rgba>& expected, const std::vector<int>& pixels,
                     int c) {
  std::vector<double> r;
  r.reserve(pixels.size());
  for (int p : pixels) r.push_back(img.px[static_cast<size_t>(p) * img.channels + c] - expected[p][c]);
  return Summarize(r);
}

MeanSe ValueStats(const Image& img, const std::vector<int>& pixels, int c) {
  std::vector<double> r;
  r.reserve(pixels.size());
  for (int p : pixels) r.push_back(img.px[static_cast<size_t>(p) * img.channels + c]);
  return Summarize(r);
}

std::string Describe(const MeanSe& s) {
  std::ostringstream o;
  o << "mean " << s.mean << " se " << s.se << " (z " << (s.se > 0 ? s.mean / s.se : 0) << ") sd " << s.sd
    << " n " << s.n;
  return o.str();
}

std::string SharedDataPath(const std::string& rel) { return std::string(PBVR_SHARED_DIR) + "/data/" + rel; }

}  // namespace pbvr::test

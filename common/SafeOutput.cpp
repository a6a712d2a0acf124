#include "common/SafeOutput.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "pbvr/Error.hpp"

namespace pbvr {
namespace fs = std::filesystem;
namespace {

// What `path` finally names once symbolic links are followed (also a dangling link's target).
fs::path Resolved(fs::path path) {
  std::error_code ec;
  for (int hops = 0; hops < 40 && fs::is_symlink(fs::symlink_status(path, ec)); ++hops) {
    const fs::path to = fs::read_symlink(path, ec);
    if (ec) break;
    path = to.is_absolute() ? to : path.parent_path() / to;
  }
  return path;
}

// A new, empty file next to `target` whose name ends with the target's extension (so writers that
// pick the format by extension pick the same one); "" and `why` set on failure.
std::string CreateTemporary(const fs::path& target, std::string& why) {
  static std::atomic<unsigned> counter{0};
  const fs::path dir = target.parent_path();
  const std::string stem = target.stem().string().substr(0, 100), ext = target.extension().string();
  for (int attempt = 0; attempt < 100; ++attempt) {
    const std::string name = "." + stem + ".pbvr-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + ext;
    const std::string temp = (dir.empty() ? fs::path(name) : dir / name).string();
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      return temp;
    }
    if (errno != EEXIST) break;
  }
  why = "cannot create a temporary file in '" + (dir.empty() ? std::string(".") : dir.string()) +
        "': " + std::strerror(errno);
  return "";
}

}  // namespace

bool SameFile(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  if (a.empty() || b.empty() || ::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

bool SamePath(const std::string& a, const std::string& b) {
  if (SameFile(a, b)) return true;
  std::error_code ea, eb;
  const fs::path pa = fs::weakly_canonical(fs::absolute(a, ea), ea), pb = fs::weakly_canonical(fs::absolute(b, eb), eb);
  return !ea && !eb && pa == pb;
}

void RefuseInput(const std::string& output, const std::vector<std::string>& inputs, const std::string& what) {
  for (const std::string& input : inputs)
    if (SameFile(output, input))
      throw UsageError(what + ": '" + output + "' is the input file '" + input + "': an output never replaces an input");
}

std::string OutputPathProblem(const std::string& path) {
  std::error_code ec;
  const fs::path dir = fs::path(path).parent_path();
  if (!dir.empty() && !fs::is_directory(dir, ec)) return "no such directory '" + dir.string() + "'";
  if (fs::is_directory(path, ec)) return "it is a directory";
  // WriteReplacing's needs: a writable file (when there is one) and a directory to add its
  // temporary to.
  if (fs::exists(path, ec) && ::access(path.c_str(), W_OK) != 0) return std::string("cannot write: ") + std::strerror(errno);
  const std::string where = fs::path(Resolved(path)).parent_path().string();
  if (::access(where.empty() ? "." : where.c_str(), W_OK | X_OK) != 0)
    return "cannot write in directory '" + (where.empty() ? std::string(".") : where) + "': " + std::strerror(errno);
  return "";
}

std::string WriteReplacing(const std::string& path, const std::function<std::string(const std::string& temp)>& write) {
  const fs::path target = Resolved(path);
  struct stat old;
  const bool exists = ::stat(target.c_str(), &old) == 0;
  if (exists && S_ISDIR(old.st_mode)) return "it is a directory";
  if (exists && ::access(target.c_str(), W_OK) != 0) return std::strerror(errno);
  std::string why;
  const std::string temp = CreateTemporary(target, why);
  if (temp.empty()) return why;
  if (exists) ::chmod(temp.c_str(), old.st_mode & 07777);
  try {
    why = write(temp);
  } catch (...) {
    ::unlink(temp.c_str());
    throw;
  }
  if (why.empty() && ::rename(temp.c_str(), target.c_str()) != 0) why = std::string("cannot rename into place: ") + std::strerror(errno);
  if (!why.empty()) ::unlink(temp.c_str());
  return why;
}

std::string WriteTextReplacing(const std::string& path, const std::string& text) {
  return WriteReplacing(path, [&](const std::string& temp) -> std::string {
    errno = 0;
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    out << text;
    out.close();
    if (out) return "";
    return errno != 0 ? std::strerror(errno) : "write failed";
  });
}

}  // namespace pbvr

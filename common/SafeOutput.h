// Output files that never replace an input and are either whole or untouched: the one place that
// decides whether an output path is one of a job's inputs, and that writes through a temporary
// file renamed into place (images, timings, difference images, partition pieces).
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace pbvr {

// True when both paths name existing files and they are the same file (device and inode, after
// following symbolic links; a hard link counts too). A path that does not exist is no input.
bool SameFile(const std::string& a, const std::string& b);

// True when `a` and `b` will be the same file: SameFile, or the same path once made absolute and
// its existing part resolved (for outputs that do not exist yet).
bool SamePath(const std::string& a, const std::string& b);

// Throws UsageError "<what>: '<output>' is the input file '<input>': an output never replaces an
// input" when `output` is one of `inputs`.
void RefuseInput(const std::string& output, const std::vector<std::string>& inputs, const std::string& what);

// Why `path` cannot be an output file ("" when it can): its directory is missing, or it is a
// directory. Checked before the work that produces it.
std::string OutputPathProblem(const std::string& path);

// Writes `path` whole or not at all. `write` writes the file it is given, a new temporary file in
// the target's directory whose name ends like the target's (same extension), and returns "" or
// why it failed; the temporary then replaces the target by rename(2). A symbolic link is written
// through (its target is replaced) and an existing target keeps its permission bits; an existing
// target that this process may not write is refused. On any failure the temporary is removed, the
// old file is left as it was and the reason is returned; "" on success.
std::string WriteReplacing(const std::string& path, const std::function<std::string(const std::string& temp)>& write);

// WriteReplacing of `text`.
std::string WriteTextReplacing(const std::string& path, const std::string& text);

}  // namespace pbvr

// VTK error capture for the mesh readers (internal to node/mesh). VTK reports errors through
// observers or its output window, never by throwing; these classes keep VTK and the C libraries
// under it silent while reading and turn the first error into a DataError.
#pragma once
#include <string>

#include <vtkLogger.h>
#include <vtkNew.h>
#include <vtkOutputWindow.h>
#include <vtkSmartPointer.h>

class vtkObject;

namespace pbvr::mesh_detail {

// The first VTK error message seen, reduced to one line without file/line/object prefixes.
class ErrorTrap {
 public:
  void Record(const char* text) {
    if (first_.empty() && text) first_ = OneLine(text);
  }
  // Throws DataError "PATH: message" if an error was recorded.
  void Check(const std::string& path) const;

 private:
  static std::string OneLine(std::string s);
  std::string first_;
};

// An output window that hands errors to an ErrorTrap and drops everything else.
class TrapWindow : public vtkOutputWindow {
 public:
  static TrapWindow* New();
  vtkTypeMacro(TrapWindow, vtkOutputWindow);
  void DisplayErrorText(const char* text) override {
    if (trap) trap->Record(text);
  }
  void DisplayText(const char*) override {}
  void DisplayWarningText(const char*) override {}
  void DisplayGenericWarningText(const char*) override {}
  void DisplayDebugText(const char*) override {}
  ErrorTrap* trap = nullptr;
};

// While alive, VTK prints nothing (output window, logger) and every error lands in the trap.
// Not thread-safe: VTK's output window and logger are process-wide.
class QuietVtk {
 public:
  QuietVtk();
  ~QuietVtk();
  QuietVtk(const QuietVtk&) = delete;
  QuietVtk& operator=(const QuietVtk&) = delete;

  // Routes `obj`'s ErrorEvent to the trap (so it never reaches any output window).
  void Watch(vtkObject* obj);
  void Check(const std::string& path) const { trap_.Check(path); }

 private:
  ErrorTrap trap_;
  vtkNew<TrapWindow> window_;
  vtkSmartPointer<vtkOutputWindow> previousWindow_;
  vtkLogger::Verbosity previousVerbosity_ = vtkLogger::VERBOSITY_INFO;
};

// While alive, file descriptor 2 goes to /dev/null. The Exodus/netCDF/HDF5 C libraries print
// their errors straight to stderr (vtkExodusIIReader turns Exodus' verbose mode on); VTK reports
// the same failures through the trap.
class MuteStderr {
 public:
  MuteStderr();
  ~MuteStderr();
  MuteStderr(const MuteStderr&) = delete;
  MuteStderr& operator=(const MuteStderr&) = delete;

 private:
  int saved_ = -1;
};

}  // namespace pbvr::mesh_detail

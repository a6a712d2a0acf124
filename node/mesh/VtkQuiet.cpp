// VTK error capture: the trap, the output window and observers that feed it, and stderr muting.
#include "node/mesh/VtkQuiet.h"

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkObjectFactory.h>

#include "pbvr/Error.hpp"

namespace pbvr::mesh_detail {
namespace {

void OnVtkError(vtkObject*, unsigned long, void* clientData, void* callData) {
  static_cast<ErrorTrap*>(clientData)->Record(static_cast<const char*>(callData));
}

}  // namespace

void ErrorTrap::Check(const std::string& path) const {
  if (!first_.empty()) throw DataError(path + ": " + first_);
}

std::string ErrorTrap::OneLine(std::string s) {
  if (s.rfind("ERROR: In ", 0) == 0) s.erase(0, s.find('\n') + 1);  // "ERROR: In file, line N"
  s.erase(0, s.find_first_not_of(" \t\r\n"));
  s = s.substr(0, s.find('\n'));
  if (size_t p = s.find("): "); p != std::string::npos && s.find(" (0x") < p) s.erase(0, p + 3);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  return s.empty() ? "unreadable (VTK reported an empty error)" : s;
}

vtkStandardNewMacro(TrapWindow);

QuietVtk::QuietVtk() {
  previousWindow_ = vtkOutputWindow::GetInstance();
  window_->trap = &trap_;
  vtkOutputWindow::SetInstance(window_);
  previousVerbosity_ = vtkLogger::GetCurrentVerbosityCutoff();
  vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_OFF);
}

QuietVtk::~QuietVtk() {
  vtkLogger::SetStderrVerbosity(previousVerbosity_);
  vtkOutputWindow::SetInstance(previousWindow_);
}

void QuietVtk::Watch(vtkObject* obj) {
  vtkNew<vtkCallbackCommand> cb;
  cb->SetCallback(OnVtkError);
  cb->SetClientData(&trap_);
  obj->AddObserver(vtkCommand::ErrorEvent, cb);
}

MuteStderr::MuteStderr() {
  std::fflush(stderr);
  saved_ = dup(2);
  const int null = open("/dev/null", O_WRONLY);
  if (saved_ >= 0 && null >= 0) dup2(null, 2);
  if (null >= 0) close(null);
}

MuteStderr::~MuteStderr() {
  std::fflush(stderr);
  if (saved_ >= 0) {
    dup2(saved_, 2);
    close(saved_);
  }
}

}  // namespace pbvr::mesh_detail

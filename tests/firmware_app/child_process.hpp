// ChildProcess: spawns a test peer (server, listener, mbpoll, socat) with its stdout on a pipe; bounded
// waits.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace facecap::test {

class ChildProcess {
  public:
    // argv[0] is looked up in PATH. stderr goes to `stderr_path` (appended) or is inherited when empty.
    // Throws std::runtime_error when the process cannot be started.
    explicit ChildProcess(const std::vector<std::string>& argv, const std::string& stderr_path = "");
    ~ChildProcess();  // kills (SIGKILL) and reaps a process still running
    ChildProcess(const ChildProcess&) = delete;
    ChildProcess& operator=(const ChildProcess&) = delete;

    // The next line of stdout without its newline; nullopt at end of output or after `timeout`.
    std::optional<std::string> read_line(std::chrono::milliseconds timeout);
    // Everything until the process closes stdout or `timeout` passes.
    std::string read_all(std::chrono::milliseconds timeout);
    void signal(int sig);
    // Exit code (128 + signal when killed); nullopt if still running after `timeout`.
    std::optional<int> wait(std::chrono::milliseconds timeout);
    pid_t pid() const { return pid_; }

  private:
    pid_t pid_ = -1;
    int stdout_fd_ = -1;
    std::string pending_;
    std::optional<int> status_;
};

struct CommandResult {
    int exit_code = -1;  // -1: did not finish in time (killed)
    std::string output;  // stdout and stderr
};
// Runs a command to completion (killed after `timeout`).
CommandResult run_command(const std::vector<std::string>& argv, std::chrono::milliseconds timeout);

// A fresh empty directory under $TMPDIR (or /tmp), removed with its files by the destructor.
class TempDir {
  public:
    TempDir();
    ~TempDir();
    const std::string& path() const { return path_; }
    std::string file(const std::string& name) const { return path_ + "/" + name; }

  private:
    std::string path_;
};

}  // namespace facecap::test

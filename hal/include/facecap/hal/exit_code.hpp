// The exit codes of the programs (docs/architecture.md, "Exit codes"; listed in the man pages).
#pragma once

namespace facecap {

enum ExitCode : int {
    kExitOk = 0,       // the work is done (help and --version included)
    kExitFailure = 1,  // a runtime error or a failed result: bad input file, failed check
    kExitUsage = 2,    // the command line is wrong: unknown option, missing or invalid value, no sub-command
};

}  // namespace facecap

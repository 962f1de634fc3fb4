// Error type for bad input files: every message names the file, the line where known, and the problem.
#pragma once

#include <stdexcept>
#include <string>

namespace facecap::tracker {

class InputError : public std::runtime_error {
public:
    InputError(const std::string& file, int line, const std::string& problem)
        : std::runtime_error(format(file, line, problem)), file_(file), line_(line), problem_(problem) {}

    const std::string& file() const { return file_; }
    int line() const { return line_; }  // 1-based; 0 when the problem is not tied to a line
    const std::string& problem() const { return problem_; }

private:
    static std::string format(const std::string& file, int line, const std::string& problem) {
        return line > 0 ? file + ":" + std::to_string(line) + ": " + problem : file + ": " + problem;
    }
    std::string file_;
    int line_;
    std::string problem_;
};

}  // namespace facecap::tracker

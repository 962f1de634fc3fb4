// persons.yaml in a fit folder: each person's static shape (shape units + asymmetric terms) and the AUs fitted.
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "facecap/tracker/adapt.hpp"

namespace facecap::tools {

struct PersonFile {
    std::string aus;  // comma-separated unit keys
    std::map<std::string, tracker::PersonShape> persons;
};

void write_person_file(const std::filesystem::path& path, const PersonFile& pf);
// Throws std::runtime_error naming the file and the problem.
PersonFile read_person_file(const std::filesystem::path& path);

}  // namespace facecap::tools

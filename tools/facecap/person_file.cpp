// persons.yaml via cv::FileStorage (OpenCV core).
#include "person_file.hpp"

#include <stdexcept>

#include <opencv2/core.hpp>

namespace facecap::tools {

void write_person_file(const std::filesystem::path& path, const PersonFile& pf) {
    cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
    if (!fs.isOpened()) throw std::runtime_error(path.string() + ": cannot create");
    fs << "aus" << pf.aus;
    // A sequence of maps: person names like "01" are not valid FileStorage keys.
    fs << "persons" << "[";
    for (const auto& [name, shape] : pf.persons) {
        fs << "{";
        fs << "name" << name;
        fs << "sigma" << shape.sigma;
        fs << "asym" << shape.asym;
        fs << "}";
    }
    fs << "]";
}

PersonFile read_person_file(const std::filesystem::path& path) {
    PersonFile pf;
    try {
        cv::FileStorage fs(path.string(), cv::FileStorage::READ);
        if (!fs.isOpened()) throw std::runtime_error(path.string() + ": cannot open (run `facecap adapt` first)");
        fs["aus"] >> pf.aus;
        const cv::FileNode persons = fs["persons"];
        if (!persons.isSeq()) throw std::runtime_error(path.string() + ": no 'persons' list");
        for (const auto& node : persons) {
            std::string name;
            node["name"] >> name;
            if (name.empty()) throw std::runtime_error(path.string() + ": a person without a name");
            tracker::PersonShape s;
            node["sigma"] >> s.sigma;
            node["asym"] >> s.asym;
            if (s.sigma.empty()) throw std::runtime_error(path.string() + ": person '" + name + "' has no sigma");
            pf.persons[name] = s;
        }
    } catch (const cv::Exception& e) {
        throw std::runtime_error(path.string() + ": malformed (" + e.msg + ")");
    }
    return pf;
}

}  // namespace facecap::tools

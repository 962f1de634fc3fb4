// The shared Talking Face training fixture.
#include "tracker_fixture.hpp"

#include <cstdio>
#include <memory>

#include "facecap/hal/image_io.hpp"
#include "test_data.hpp"

namespace facecap::test {
namespace ft = facecap::tracker;

std::string talking_face_image(int i) {
    char n[64];
    std::snprintf(n, sizeof n, "talking_face/images/franck_%05d.jpg", i);
    return (data_dir() / n).string();
}

std::string talking_face_points(int i) {
    char n[64];
    std::snprintf(n, sizeof n, "talking_face/points/franck_%05d.pts", i);
    return (data_dir() / n).string();
}

cv::Mat talking_face_frame(int i) { return hal::read_luma(talking_face_image(i)); }

ft::BundleOptions talking_face_bundle_options() {
    ft::BundleOptions o;
    o.name = "talking_face_test";
    o.created = "2026-01-01T00:00:00Z";
    return o;
}

const TalkingFaceTraining& talking_face_training() {
    static std::unique_ptr<TalkingFaceTraining> t;
    if (t) return *t;
    t = std::make_unique<TalkingFaceTraining>();
    t->wfm_text = read_file(data_dir() / "candide3/candide3.wfm");
    t->model = ft::CandideModel::parse(t->wfm_text, "candide3.wfm");
    t->aus = ft::AuSelection::thesis_six(t->model);
    std::vector<ft::Landmarks> lms;
    for (int i = 0; i < 500; i += 20) {
        t->frames.push_back(i);
        lms.push_back(ft::read_pts(talking_face_points(i)));
    }
    ft::AdaptOptions opt;
    opt.aus = t->aus;
    t->fit = ft::adapt_person(t->model, lms, opt);
    const Eigen::Matrix3Xd base = ft::person_base(t->model, t->fit.shape);
    for (std::size_t k = 0; k < t->frames.size(); ++k) {
        ft::TrainingSample s;
        s.name = "franck_" + std::to_string(t->frames[k]);
        s.frame = talking_face_frame(t->frames[k]);
        s.base = base;
        s.params = {t->fit.images[k].pose, t->fit.images[k].alpha};
        t->samples.push_back(std::move(s));
    }
    t->bundle = ft::train_bundle(t->wfm_text, t->aus.to_string(t->model), t->fit.shape, t->samples,
                                 talking_face_bundle_options());
    return *t;
}

}  // namespace facecap::test

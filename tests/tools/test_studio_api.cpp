// The studio's HTTP layer (Api::handle, no sockets) against hostile requests (issue 22 defects 1, 2, 10):
// invalid UTF-8 in a path, foreign Host or Origin, a missing token, a text/plain POST, absurd parameters.
#include <gtest/gtest.h>

#include "../hal/hal_test_util.hpp"
#include "studio_http.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using namespace facecap::tools::studio;

namespace {

constexpr int kPort = 8765;

class StudioApi : public ::testing::Test {
  protected:
    void SetUp() override {
        FACECAP_REQUIRE_DATA("talking_face/images/franck_00002.jpg");
        dir_ = facecap::test::fresh_temp_dir();
        const fs::path tf = facecap::test::data_dir() / "talking_face";
        fs::create_directories(dir_ / "seq/images");
        fs::create_directories(dir_ / "seq/points");
        for (const char* s : {"franck_00000", "franck_00001", "franck_00002"}) {
            fs::create_symlink(tf / "images" / (std::string(s) + ".jpg"), dir_ / "seq/images" / (std::string(s) + ".jpg"));
            fs::create_symlink(tf / "points" / (std::string(s) + ".pts"), dir_ / "seq/points" / (std::string(s) + ".pts"));
        }
        StudioOptions o;
        o.sequence = (dir_ / "seq").string();
        o.out = (dir_ / "fit").string();
        o.wfm = (facecap::test::data_dir() / "candide3/candide3.wfm").string();
        o.self_exe = "/bin/false";
        studio_ = std::make_unique<Studio>(o);
        api_ = std::make_unique<Api>(*studio_, make_token(), kPort);
    }
    HttpRequest req(std::string method, std::string path, std::string body = {}) const {
        HttpRequest r;
        r.method = std::move(method);
        r.path = std::move(path);
        r.host = "127.0.0.1:" + std::to_string(kPort);
        r.token_header = api_->token();
        r.body = std::move(body);
        if (r.method == "POST") r.content_type = "application/json";
        return r;
    }
    // The reply, checked to be a JSON error when the status is not 2xx.
    HttpReply call(const HttpRequest& r) const {
        HttpReply rep = api_->handle(r);
        if (rep.status >= 300) {
            EXPECT_EQ(rep.content_type, "application/json");
            const json j = json::parse(rep.body);  // throws (fails the test) if not JSON
            EXPECT_TRUE(j.contains("error")) << rep.body;
        }
        return rep;
    }
    fs::path dir_;
    std::unique_ptr<Studio> studio_;
    std::unique_ptr<Api> api_;
};

}  // namespace

TEST_F(StudioApi, InvalidUtf8InThePathIsA404NotACrash) {
    EXPECT_EQ(call(req("GET", "/\xff")).status, 404);
    EXPECT_EQ(call(req("GET", "/api/frame/\xff\xfe/image")).status, 404);
    EXPECT_EQ(call(req("POST", "/api/\xc3")).status, 404);
    // Invalid UTF-8 in a JSON body is a 400, not an exception either.
    EXPECT_EQ(call(req("POST", "/api/frame/0/status", "{\"status\": \"\xff\"}")).status, 400);
    EXPECT_EQ(call(req("GET", "/api/session")).status, 200);
}

TEST_F(StudioApi, HostOriginTokenAndContentTypeAreChecked) {
    // The page carries the token; a foreign Host gets neither page nor token (DNS rebinding).
    HttpReply page = call(req("GET", "/"));
    ASSERT_EQ(page.status, 200);
    EXPECT_NE(page.body.find("<meta name=\"facecap-token\" content=\"" + api_->token() + "\">"), std::string::npos);
    for (const char* host : {"evil.example:8765", "127.0.0.1", "127.0.0.1:80", "localhost:87650", "", "0.0.0.0:8765"}) {
        HttpRequest r = req("GET", "/");
        r.host = host;
        const HttpReply rep = call(r);
        EXPECT_EQ(rep.status, 403) << host;
        EXPECT_EQ(rep.body.find(api_->token()), std::string::npos) << host;
    }
    HttpRequest r = req("GET", "/api/session");
    r.host = "localhost:8765";
    EXPECT_EQ(call(r).status, 200);
    // Cross-site: a foreign Origin is refused even with the token; the own origin passes.
    r = req("POST", "/api/save", "{}");
    r.origin = "http://evil.example";
    EXPECT_EQ(call(r).status, 403);
    r.origin = "http://127.0.0.1:8765";
    EXPECT_EQ(call(r).status, 200);
    // The token: required on every API call, wrong or missing refused; ?token= only for GET.
    for (const std::string& token : {std::string(), std::string("0123"), api_->token().substr(1) + "x"}) {
        r = req("GET", "/api/session");
        r.token_header = token;
        EXPECT_EQ(call(r).status, 403) << token;
    }
    r = req("GET", "/api/frame/0/image");
    r.token_header.clear();
    r.token_query = api_->token();
    EXPECT_EQ(call(r).status, 200);
    r = req("POST", "/api/frame/0/reset", "{}");
    r.token_header.clear();
    r.token_query = api_->token();
    EXPECT_EQ(call(r).status, 403);
    // The CSRF of the issue: text/plain POST /api/train. Refused (no token) and, with the token, 415.
    r = req("POST", "/api/train", R"({"name": "csrf"})");
    r.content_type = "text/plain";
    r.token_header.clear();
    EXPECT_EQ(call(r).status, 403);
    r.token_header = api_->token();
    EXPECT_EQ(call(r).status, 415);
    r.content_type = "application/x-www-form-urlencoded";
    EXPECT_EQ(call(r).status, 415);
    EXPECT_FALSE(fs::exists(dir_ / "fit/csrf.fcm"));
    EXPECT_EQ(json::parse(call(req("GET", "/api/train")).body)["state"], "idle");
}

TEST_F(StudioApi, ParametersAreRangeCheckedBeforeTheyAreStored) {
    const json before = json::parse(call(req("GET", "/api/frame/0")).body)["params"];
    auto with = [&](const char* key, double v) {
        json p = before;
        p[key] = v;
        return call(req("POST", "/api/frame/0/params", json{{"params", p}}.dump())).status;
    };
    for (double v : {1e308, -1e308, 1e6, 0.0, -5.0}) EXPECT_EQ(with("scale", v), 400) << v;
    for (double v : {1e308, 1e5, -1e5}) {
        EXPECT_EQ(with("tx", v), 400) << v;
        EXPECT_EQ(with("ty", v), 400) << v;
    }
    for (double v : {181.0, -400.0, 1e308}) {
        EXPECT_EQ(with("rx", v), 400) << v;
        EXPECT_EQ(with("ry", v), 400) << v;
        EXPECT_EQ(with("rz", v), 400) << v;
    }
    json p = before;
    if (!p["alpha"].empty()) {
        p["alpha"][0] = 1e308;
        EXPECT_EQ(call(req("POST", "/api/frame/0/params", json{{"params", p}}.dump())).status, 400);
    }
    EXPECT_EQ(json::parse(call(req("GET", "/api/frame/0")).body)["params"], before);
    // In range: stored, and the frame can be accepted and saved whole.
    EXPECT_EQ(with("rx", 30.0), 200);
    EXPECT_EQ(call(req("POST", "/api/frame/0/status", R"({"status": "accepted"})")).status, 200);
    EXPECT_EQ(call(req("POST", "/api/save", "{}")).status, 200);
    EXPECT_TRUE(fs::exists(dir_ / "fit/franck_00000.gsa"));
}

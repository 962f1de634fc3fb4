// libFuzzer target: the studio's HTTP API handlers (Api::handle: Host/Origin/token/content-type checks,
// routing, the JSON bodies of fit/params/status/train) on a studio over two Talking Face frames.
// Input: "METHOD PATH\n", header lines "Name: value\n", an empty line, then the body; the word TOKEN in
// it stands for this run's token, so the fuzzer reaches the handlers behind the token check. Needs
// FACECAP_DATA (the CANDIDE-3 .wfm and two frames); training runs /bin/true instead of facecap.
#include <cstdio>
#include <cstdlib>

#include "fuzz_util.hpp"
#include "studio_http.hpp"

namespace fs = std::filesystem;
namespace st = facecap::tools::studio;

namespace {
constexpr int kPort = 8765;

st::Api& api() {
    static std::unique_ptr<st::Studio> studio;
    static std::unique_ptr<st::Api> a;
    if (!a) {
        const char* env = std::getenv("FACECAP_DATA");
        const fs::path data = env && *env ? fs::path(env) : fs::path(FACECAP_DATA_DEFAULT);
        if (!fs::exists(data / "candide3/candide3.wfm") || !fs::exists(data / "talking_face/images")) {
            std::fprintf(stderr,
                         "fuzz_studio_api: needs FACECAP_DATA (candide3/, talking_face/): not in %s\n",
                         data.c_str());
            std::exit(1);
        }
        const fs::path seq = facecap::fuzz::scratch_dir() / "seq";
        fs::create_directories(seq / "images");
        fs::create_directories(seq / "points");
        for (const char* s : {"franck_00000", "franck_00001"}) {
            fs::copy_file(data / "talking_face/images" / (std::string(s) + ".jpg"),
                          seq / "images" / (std::string(s) + ".jpg"), fs::copy_options::overwrite_existing);
            fs::copy_file(data / "talking_face/points" / (std::string(s) + ".pts"),
                          seq / "points" / (std::string(s) + ".pts"), fs::copy_options::overwrite_existing);
        }
        st::StudioOptions o;
        o.sequence = seq.string();
        o.out = (facecap::fuzz::scratch_dir() / "fit").string();
        o.wfm = (data / "candide3/candide3.wfm").string();
        o.self_exe = "/bin/true";
        studio = std::make_unique<st::Studio>(o);
        a = std::make_unique<st::Api>(*studio, "0123456789abcdef0123456789abcdef", kPort);
    }
    return *a;
}

std::string with_token(std::string s) {
    for (std::size_t at; (at = s.find("TOKEN")) != std::string::npos;) s.replace(at, 5, api().token());
    return s;
}

std::string_view next_line(std::string_view& in) {
    const auto nl = in.find('\n');
    const std::string_view line = in.substr(0, nl);
    in.remove_prefix(nl == std::string_view::npos ? in.size() : nl + 1);
    return line;
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    api();
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::string_view in = facecap::fuzz::as_text(data, size);
    st::HttpRequest r;
    const std::string_view first = next_line(in);
    const auto sp = first.find(' ');
    r.method = std::string(first.substr(0, sp));
    std::string target = sp == std::string_view::npos ? std::string() : std::string(first.substr(sp + 1));
    if (const auto q = target.find("?token="); q != std::string::npos) {
        r.token_query = with_token(target.substr(q + 7));
        target.resize(q);
    }
    r.path = target;
    r.host = "127.0.0.1:" + std::to_string(kPort);
    for (std::string_view h; !(h = next_line(in)).empty();) {
        const auto colon = h.find(": ");
        if (colon == std::string_view::npos) continue;
        const std::string name(h.substr(0, colon)), value = with_token(std::string(h.substr(colon + 2)));
        if (name == "Host")
            r.host = value;
        else if (name == "Origin")
            r.origin = value;
        else if (name == "Content-Type")
            r.content_type = value;
        else if (name == "X-Facecap-Token")
            r.token_header = value;
    }
    r.body = std::string(in);
    const st::HttpReply reply = api().handle(r);
    if (reply.status < 200 || reply.status > 599) std::abort();
    if (reply.status >= 300) {
        // Every refusal is JSON with an error message (json::parse throws, i.e. crashes, otherwise).
        const auto j = st::json::parse(reply.body);
        if (!j.contains("error")) std::abort();
    } else {
        // Served only to the studio's own Host and Origin, and an API answer only with this run's token.
        const std::string port = ":" + std::to_string(kPort);
        if (r.host != "127.0.0.1" + port && r.host != "localhost" + port) std::abort();
        if (!r.origin.empty() && r.origin != "http://127.0.0.1" + port &&
            r.origin != "http://localhost" + port)
            std::abort();
        const bool token =
            r.token_header == api().token() || (r.method == "GET" && r.token_query == api().token());
        if (r.path.rfind("/api/", 0) == 0 && !token) std::abort();
    }
    return 0;
}

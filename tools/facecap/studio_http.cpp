// `facecap studio`: the HTTP layer (checks, routing, JSON replies), independent of the socket server.
#include "studio_http.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <charconv>
#include <cstdio>
#include <regex>
#include <string_view>

namespace facecap::tools::studio {
struct Asset {
    const char* path;
    const char* type;
    const unsigned char* data;
    std::size_t size;
};
extern const Asset kAssets[];
extern const std::size_t kAssetCount;

namespace {

HttpReply json_reply(const json& j, int status = 200) {
    return {status, "application/json", dump_json(j)};
}

HttpReply error_reply(int status, const std::string& message) {
    return json_reply({{"error", message}}, status);
}

// Frame index of "/api/frame/N..." (digits only, at most 9 of them), or -1.
bool parse_index(const std::string& s, int& out) {
    if (s.empty() || s.size() > 9) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool same_token(const std::string& a, const std::string& b) {
    if (a.size() != b.size() || a.empty()) return false;
    unsigned char diff = 0;
    for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
    return diff == 0;
}

bool is_json_type(const std::string& content_type) {
    const std::string t = content_type.substr(0, content_type.find(';'));
    std::string lower;
    for (char c : t)
        if (c != ' ' && c != '\t') lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return lower == "application/json";
}

json body_of(const HttpRequest& req) {
    try {
        return json::parse(req.body.empty() ? std::string("{}") : req.body);
    } catch (const json::exception& e) {
        throw StudioError(400, std::string("malformed JSON in the request body: ") + e.what());
    }
}

// The page with this run's token in a <meta> the script reads.
std::string page_with_token(const Asset& a, const std::string& token) {
    std::string html(reinterpret_cast<const char*>(a.data), a.size);
    const std::string meta = "<head>\n<meta name=\"facecap-token\" content=\"" + token + "\">";
    if (const auto at = html.find("<head>"); at != std::string::npos) html.replace(at, 6, meta);
    return html;
}

}  // namespace

std::string dump_json(const json& j) {
    return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string make_token() {
    unsigned char raw[16];
    const int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    const bool ok = fd >= 0 && ::read(fd, raw, sizeof raw) == static_cast<ssize_t>(sizeof raw);
    if (fd >= 0) ::close(fd);
    if (!ok) throw std::runtime_error("studio: cannot read /dev/urandom for the session token");
    std::string t;
    char hex[3];
    for (unsigned char b : raw) {
        std::snprintf(hex, sizeof hex, "%02x", b);
        t += hex;
    }
    return t;
}

namespace {
// `s` is "<name>:<port>". Compared piece by piece: GCC 12 at -O3 calls "literal" + std::string here an
// overlapping memcpy (-Werror=restrict false positive; the release build failed).
bool is_name_port(std::string_view s, std::string_view name, int port) {
    const std::string p = std::to_string(port);
    return s.size() == name.size() + 1 + p.size() && s.substr(0, name.size()) == name && s[name.size()] == ':' &&
           s.substr(name.size() + 1) == p;
}
}  // namespace

bool Api::host_ok(const std::string& host) const {
    return is_name_port(host, "127.0.0.1", port_) || is_name_port(host, "localhost", port_);
}

bool Api::origin_ok(const std::string& origin) const {
    return origin.empty() || is_name_port(origin, "http://127.0.0.1", port_) ||
           is_name_port(origin, "http://localhost", port_);
}

HttpReply Api::handle(const HttpRequest& req) const {
    try {
        if (!host_ok(req.host))
            return error_reply(403, "Host '" + req.host + "' refused: the studio answers only to 127.0.0.1:" +
                                        std::to_string(port_) + " or localhost:" + std::to_string(port_));
        if (!origin_ok(req.origin))
            return error_reply(403, "Origin '" + req.origin + "' refused: only the studio's own page may call it");
        return route(req);
    } catch (const StudioError& e) {
        return error_reply(e.status(), e.what());
    } catch (const std::exception& e) {
        return error_reply(500, e.what());
    }
}

HttpReply Api::route(const HttpRequest& req) const {
    const std::string& path = req.path;
    if (path.rfind("/api/", 0) != 0) {
        if (req.method != "GET" && req.method != "HEAD")
            return error_reply(405, req.method + " " + path + ": the page is read only");
        for (std::size_t i = 0; i < kAssetCount; ++i) {
            const Asset& a = kAssets[i];
            if (path != a.path) continue;
            if (std::string(a.type).rfind("text/html", 0) == 0) return {200, a.type, page_with_token(a, token_)};
            return {200, a.type, std::string(reinterpret_cast<const char*>(a.data), a.size)};
        }
        return error_reply(404, "no such page or API: " + path);
    }
    const bool get = req.method == "GET", post = req.method == "POST";
    if (!same_token(req.token_header, token_) && !(get && same_token(req.token_query, token_)))
        return error_reply(403, "missing or wrong studio token (X-Facecap-Token): reload the page");
    if (post && !is_json_type(req.content_type))
        return error_reply(415, "POST " + path + " needs Content-Type: application/json, not '" +
                                    req.content_type + "'");
    if (!get && !post) return error_reply(405, req.method + " " + path + ": only GET and POST");
    if (path == "/api/session" && get) return json_reply(st_.session());
    if (path == "/api/save" && post) return json_reply(st_.save());
    if (path == "/api/train" && post) return json_reply(st_.start_train(body_of(req)));
    if (path == "/api/train" && get) return json_reply(st_.train_status());
    if (path == "/api/take" && get) return json_reply(st_.take());
    static const std::regex frame_re(R"(/api/frame/([^/]*)(/(image|fit|params|status|reset|add))?)");
    std::smatch m;
    if (!std::regex_match(path, m, frame_re)) return error_reply(404, "no such page or API: " + path);
    int index = 0;
    if (!parse_index(m[1].str(), index)) throw StudioError(404, "bad frame index '" + m[1].str() + "'");
    const std::string what = m[3].str();
    if (what.empty() && get) {
        const json j = st_.frame(index);
        return json_reply(j, j.contains("error") ? 422 : 200);
    }
    if (what == "image" && get) {
        const auto jpeg = st_.frame_jpeg(index);
        return {200, "image/jpeg", std::string(reinterpret_cast<const char*>(jpeg.data()), jpeg.size())};
    }
    if (!post || what.empty() || what == "image")
        return error_reply(405, req.method + " " + path + ": wrong method");
    if (what == "fit") return json_reply(st_.fit(index, body_of(req)));
    if (what == "params") return json_reply(st_.set_params(index, body_of(req)));
    if (what == "status") return json_reply(st_.set_status(index, body_of(req)));
    if (what == "add") return json_reply(st_.add(index));
    return json_reply(st_.reset(index));
}

}  // namespace facecap::tools::studio

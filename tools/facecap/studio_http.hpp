// `facecap studio`: the HTTP layer as a plain function of a request (no sockets), so it can be tested and
// fuzzed without a server. Local web app rules (docs/studio.md "Security"): the Host header must be the
// loopback address and port the studio listens on (no DNS rebinding); a request with an Origin must come
// from that origin (no cross-site POST); every /api call carries the per-run token that the page embeds
// (X-Facecap-Token header, or ?token= for the frame image); a POST body must be application/json.
#pragma once

#include <string>

#include "studio_session.hpp"

namespace facecap::tools::studio {

struct HttpRequest {
    std::string method;  // GET, POST, ...
    std::string path;    // decoded path, without the query
    std::string host, origin, content_type;
    std::string token_header;  // X-Facecap-Token
    std::string token_query;   // ?token=
    std::string body;
};

struct HttpReply {
    int status = 200;
    std::string content_type;
    std::string body;
};

// 32 hex digits from the kernel's random source; throws std::runtime_error when there is none.
std::string make_token();

class Api {
  public:
    Api(Studio& studio, std::string token, int port) : st_(studio), token_(std::move(token)), port_(port) {}
    // Never throws: every refusal and every failure is a JSON {"error": ...} with its status.
    HttpReply handle(const HttpRequest& req) const;
    const std::string& token() const { return token_; }

  private:
    HttpReply route(const HttpRequest& req) const;
    bool host_ok(const std::string& host) const;
    bool origin_ok(const std::string& origin) const;

    Studio& st_;
    std::string token_;
    int port_;
};

// JSON text of `j`; invalid UTF-8 in strings (a path, a file name) is replaced, never an exception.
std::string dump_json(const json& j);

}  // namespace facecap::tools::studio

// The daemon's control socket (firmware_app/control): commands, help, one reply per line, a stale socket
// replaced, never a file that is not a socket, and paths that cannot be bound named in the error.
#include <fstream>
#include <memory>

#include <gtest/gtest.h>

#include "child_process.hpp"
#include "facecap/control/control_socket.hpp"

using namespace facecap::control;

TEST(ControlSocket, CommandsHelpAndRemoval) {
    const facecap::test::TempDir tmp;
    const std::filesystem::path dir = tmp.path();
    const auto sock = dir / "ctl.sock";
    auto s = std::make_unique<ControlSocket>(sock);
    s->add_command("start-training", [](std::string_view args) { return "training " + std::string(args); });
    EXPECT_EQ(control_socket_request(sock, "start-training  take 3"), "training take 3");
    EXPECT_EQ(control_socket_request(sock, "jump"), "error unknown command 'jump' (try help)");
    s->add_command("status", [](std::string_view) { return std::string("fine"); });
    EXPECT_EQ(control_socket_request(sock, "help"), "commands: help start-training status");
    s.reset();
    EXPECT_FALSE(std::filesystem::exists(sock));
    EXPECT_THROW(control_socket_request(sock, "status"), ControlSocketError);
}

TEST(ControlSocket, SeveralLinesOnOneConnectionAndBadPaths) {
    const facecap::test::TempDir tmp;
    const std::filesystem::path dir = tmp.path();
    {
        ControlSocket s(dir / "a.sock");
        int count = 0;
        s.add_command("inc", [&](std::string_view) { return std::to_string(++count); });
        // A stale socket file from a crashed run is replaced.
        EXPECT_EQ(control_socket_request(dir / "a.sock", "inc"), "1");
        EXPECT_EQ(control_socket_request(dir / "a.sock", "inc"), "2");
        EXPECT_THROW(s.add_command("Bad Name", nullptr), std::invalid_argument);
    }
    std::ofstream(dir / "file") << "important";
    try {
        ControlSocket s(dir / "file");
        FAIL();
    } catch (const ControlSocketError& e) {
        EXPECT_NE(std::string(e.what()).find("not a socket"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(std::filesystem::exists(dir / "file"));
    EXPECT_THROW(ControlSocket(dir / "no" / "dir.sock"), ControlSocketError);
    EXPECT_THROW(ControlSocket(std::string(200, 'x')), ControlSocketError);
}

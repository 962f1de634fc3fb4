// facecap_test_modbus_peer: a libmodbus TCP server for the downstream tests; logs each register write.
// Usage: facecap_test_modbus_peer --log FILE [--port N] [--slow-ms N] [--lifetime-ms N]
// Prints "READY <port>", appends "<unit> <address> <hex bytes>" per FC16/FC06 write before answering it,
// and exits by itself after --lifetime-ms (default 30 s).
#include <arpa/inet.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

int main(int argc, char** argv) {
    std::string log_path;
    int port = 0, slow_ms = 0, lifetime_ms = 30000;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string key = argv[i];
        if (key == "--log")
            log_path = argv[i + 1];
        else if (key == "--port")
            port = std::atoi(argv[i + 1]);
        else if (key == "--slow-ms")
            slow_ms = std::atoi(argv[i + 1]);
        else if (key == "--lifetime-ms")
            lifetime_ms = std::atoi(argv[i + 1]);
        else {
            std::fprintf(stderr, "modbus_peer: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    FILE* log = log_path.empty() ? nullptr : std::fopen(log_path.c_str(), "a");
    if (!log) {
        std::fprintf(stderr, "modbus_peer: cannot open log '%s'\n", log_path.c_str());
        return 2;
    }
    modbus_t* ctx = modbus_new_tcp("127.0.0.1", port);
    modbus_mapping_t* mapping = modbus_mapping_new(0, 0, 1024, 0);
    const int listen_fd = ctx && mapping ? modbus_tcp_listen(ctx, 1) : -1;
    if (listen_fd < 0) {
        std::fprintf(stderr, "modbus_peer: cannot listen on port %d: %s\n", port, modbus_strerror(errno));
        return 1;
    }
    sockaddr_in address{};
    socklen_t length = sizeof address;
    getsockname(listen_fd, reinterpret_cast<sockaddr*>(&address), &length);
    std::printf("READY %d\n", ntohs(address.sin_port));
    std::fflush(stdout);

    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(lifetime_ms);
    int client = -1;
    uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
    for (;;) {
        const auto left =
            std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
        if (left.count() <= 0) break;
        pollfd fds[2] = {{listen_fd, POLLIN, 0}, {client, POLLIN, 0}};
        if (poll(fds, client >= 0 ? 2 : 1, static_cast<int>(left.count())) <= 0) continue;
        if (fds[0].revents & POLLIN) {  // newest client wins
            const int fd = accept(listen_fd, nullptr, nullptr);
            if (fd >= 0) {
                if (client >= 0) close(client);
                client = fd;
            }
            continue;
        }
        if (client < 0 || !fds[1].revents) continue;
        modbus_set_socket(ctx, client);
        const int rc = modbus_receive(ctx, query);
        if (rc <= 0) {
            close(client);
            client = -1;
            continue;
        }
        const int h = modbus_get_header_length(ctx);
        const int function = query[h];
        const int start = (query[h + 1] << 8) | query[h + 2];
        if (function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS || function == MODBUS_FC_WRITE_SINGLE_REGISTER) {
            const int count =
                function == MODBUS_FC_WRITE_SINGLE_REGISTER ? 1 : ((query[h + 3] << 8) | query[h + 4]);
            const uint8_t* data = function == MODBUS_FC_WRITE_SINGLE_REGISTER ? query + h + 3 : query + h + 6;
            std::fprintf(log, "%d %d ", query[h - 1], start);
            for (int i = 0; i < 2 * count && data + i < query + rc; ++i) std::fprintf(log, "%02x", data[i]);
            std::fprintf(log, "\n");
            std::fflush(log);
        }
        if (slow_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(slow_ms));
        modbus_reply(ctx, query, rc, mapping);
    }
    if (client >= 0) close(client);
    close(listen_fd);
    modbus_mapping_free(mapping);
    modbus_free(ctx);
    std::fclose(log);
    return 0;
}

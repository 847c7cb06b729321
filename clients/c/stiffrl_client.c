/*
 * stiffrl_client.c — reference C client of `stiffrl serve` (protocol version 1, docs/protocol.md).
 *
 * One file, C99 + POSIX sockets, no dependency, and no allocation after stiffrl_connect(): a
 * real-time controller embeds the part above "demo program" (compile with -DSTIFFRL_CLIENT_NO_MAIN)
 * and calls, every agent period,
 *
 *     int action; double k[36];
 *     int rc = stiffrl_request(&client, state, deadline_ms, &action, k);
 *
 * rc == 0: `action` and its K0 (6x6, row-major, SI) answer this state. rc == STIFFRL_ETIMEOUT:
 * no reply within deadline_ms (the late reply is skipped by the next call); keep the last K or
 * switch to the safe one — the watchdog is the caller's. Other negative codes: the connection is
 * gone (reconnect with stiffrl_connect) or the server refused the state (STIFFRL_ESERVER with
 * client.error_code, e.g. 4 for a NaN state; the connection stays usable then).
 *
 * Build the demo:   cc -O2 -Wall -Wextra -o stiffrl_client stiffrl_client.c
 * Run:              ./stiffrl_client HOST PORT [--token-file FILE] [--bench SECONDS HZ] < states.txt
 *   without --bench: one state (8 numbers) per input line → "seq action k0 … k35" per output line;
 *   with --bench:    requests for SECONDS at HZ per second (0: flat out) → one latency (µs) per line.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#define STIFFRL_PROTOCOL_VERSION 1
#define STIFFRL_MAX_ACTIONS 32
#define STIFFRL_MAX_TERMS 8
#define STIFFRL_MAX_NAME 64
#define STIFFRL_RX 32768

enum { STIFFRL_OK = 0, STIFFRL_ECONNECT = -1, STIFFRL_ETIMEOUT = -2, STIFFRL_ECLOSED = -3,
       STIFFRL_ESERVER = -4, STIFFRL_EPROTO = -5 };
enum { MSG_HELLO = 1, MSG_WELCOME = 2, MSG_REQUEST = 3, MSG_REPLY = 4, MSG_ERROR = 127 };

typedef struct {
    int row, col;
    double amplitude, omega_rad_s, phase_rad;
} stiffrl_term;

typedef struct {
    int fd;
    uint32_t seq;
    /* from the WELCOME */
    int n_actions;
    int clock; /* 0: K(t)'s t is the time since selection; 1: episode time */
    double controller_period_s, admittance_period_s, agent_period_s;
    uint8_t task_sha256[32];
    char names[STIFFRL_MAX_ACTIONS][STIFFRL_MAX_NAME + 1];
    double k[STIFFRL_MAX_ACTIONS][36];
    int n_terms[STIFFRL_MAX_ACTIONS];
    stiffrl_term terms[STIFFRL_MAX_ACTIONS][STIFFRL_MAX_TERMS];
    /* last ERROR frame received */
    int error_code;
    char error_message[201];
    /* receive buffer: bytes [0, rx_len) not yet parsed */
    uint8_t rx[STIFFRL_RX];
    size_t rx_len;
} stiffrl_client;

/* ---------------------------------------------------------------- little-endian helpers */
static void put_u32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
static uint32_t get_u32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static void put_f64(uint8_t *p, double d) {
    uint64_t v; memcpy(&v, &d, 8);
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}
static double get_f64(const uint8_t *p) {
    uint64_t v = 0; double d;
    for (int i = 0; i < 8; i++) v |= (uint64_t)p[i] << (8 * i);
    memcpy(&d, &v, 8);
    return d;
}
static void header(uint8_t *p, int type, uint32_t len) {
    p[0] = 'S'; p[1] = 'K'; p[2] = STIFFRL_PROTOCOL_VERSION; p[3] = (uint8_t)type; put_u32(p + 4, len);
}
static int64_t now_ns(void) {
    struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int send_all(int fd, const uint8_t *p, size_t n) {
    while (n > 0) {
        ssize_t w = send(fd, p, n, MSG_NOSIGNAL);
        if (w < 0) { if (errno == EINTR) continue; return STIFFRL_ECLOSED; }
        p += w; n -= (size_t)w;
    }
    return STIFFRL_OK;
}

/* The next complete frame (type, payload pointer into rx, length) before deadline_ns. The caller
 * consumes it with stiffrl_consume. */
static int read_frame(stiffrl_client *c, int64_t deadline_ns, int *type, const uint8_t **payload, uint32_t *len) {
    for (;;) {
        if (c->rx_len >= 8) {
            const uint8_t *h = c->rx;
            if (h[0] != 'S' || h[1] != 'K' || h[2] != STIFFRL_PROTOCOL_VERSION) return STIFFRL_EPROTO;
            uint32_t n = get_u32(h + 4);
            if (n > STIFFRL_RX - 8) return STIFFRL_EPROTO;
            if (c->rx_len >= 8 + (size_t)n) { *type = h[3]; *payload = h + 8; *len = n; return STIFFRL_OK; }
        }
        int64_t left = deadline_ns - now_ns();
        if (left <= 0) return STIFFRL_ETIMEOUT;
        struct pollfd pfd = { c->fd, POLLIN, 0 };
        int ms = (int)((left + 999999) / 1000000);
        int r = poll(&pfd, 1, ms);
        if (r < 0) { if (errno == EINTR) continue; return STIFFRL_ECLOSED; }
        if (r == 0) continue; /* re-check the deadline */
        ssize_t got = recv(c->fd, c->rx + c->rx_len, STIFFRL_RX - c->rx_len, 0);
        if (got == 0) return STIFFRL_ECLOSED;
        if (got < 0) { if (errno == EINTR || errno == EAGAIN) continue; return STIFFRL_ECLOSED; }
        c->rx_len += (size_t)got;
    }
}
static void consume(stiffrl_client *c, uint32_t len) {
    size_t used = 8 + (size_t)len;
    memmove(c->rx, c->rx + used, c->rx_len - used);
    c->rx_len -= used;
}
static void take_error(stiffrl_client *c, const uint8_t *p, uint32_t len) {
    c->error_code = -1; c->error_message[0] = 0;
    if (len < 8) return;
    c->error_code = p[4] | p[5] << 8;
    size_t n = (size_t)(p[6] | p[7] << 8);
    if (n > len - 8) n = len - 8;
    if (n > 200) n = 200;
    memcpy(c->error_message, p + 8, n); c->error_message[n] = 0;
}

static int parse_welcome(stiffrl_client *c, const uint8_t *p, uint32_t len) {
    if (len < 32 + 4 + 24) return STIFFRL_EPROTO;
    c->n_actions = p[0]; c->clock = p[1];
    c->controller_period_s = get_f64(p + 4);
    c->admittance_period_s = get_f64(p + 12);
    c->agent_period_s = get_f64(p + 20);
    memcpy(c->task_sha256, p + 28, 32);
    if (c->n_actions < 1 || c->n_actions > STIFFRL_MAX_ACTIONS) return STIFFRL_EPROTO;
    uint32_t off = 60;
    for (int a = 0; a < c->n_actions; a++) {
        if (off + 1 > len) return STIFFRL_EPROTO;
        uint32_t nl = p[off++];
        if (nl < 1 || nl > STIFFRL_MAX_NAME || off + nl + 288 + 1 > len) return STIFFRL_EPROTO;
        memcpy(c->names[a], p + off, nl); c->names[a][nl] = 0; off += nl;
        for (int i = 0; i < 36; i++) c->k[a][i] = get_f64(p + off + 8 * i);
        off += 288;
        int nt = p[off++];
        if (nt > STIFFRL_MAX_TERMS || off + 26u * (uint32_t)nt > len) return STIFFRL_EPROTO;
        c->n_terms[a] = nt;
        for (int t = 0; t < nt; t++) {
            stiffrl_term *tm = &c->terms[a][t];
            tm->row = p[off]; tm->col = p[off + 1];
            tm->amplitude = get_f64(p + off + 2); tm->omega_rad_s = get_f64(p + off + 10);
            tm->phase_rad = get_f64(p + off + 18);
            off += 26;
        }
    }
    return off == len ? STIFFRL_OK : STIFFRL_EPROTO;
}

/* ---------------------------------------------------------------- the API */
void stiffrl_close(stiffrl_client *c) {
    if (c->fd >= 0) close(c->fd);
    c->fd = -1;
}

/* Connect, send HELLO (token may be NULL), read the WELCOME into *c. 0 or a negative code. */
int stiffrl_connect(stiffrl_client *c, const char *host, const char *port, const uint8_t *token,
                    size_t token_len, int timeout_ms) {
    memset(c, 0, sizeof *c);
    c->fd = -1;
    if (token_len > 512) return STIFFRL_ECONNECT;
    struct addrinfo hints, *res = NULL, *ai;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC; hints.ai_socktype = SOCK_STREAM;
    if (getaddrinfo(host, port, &hints, &res) != 0) return STIFFRL_ECONNECT;
    for (ai = res; ai; ai = ai->ai_next) {
        int fd = socket(ai->ai_family, ai->ai_socktype, ai->ai_protocol);
        if (fd < 0) continue;
        if (connect(fd, ai->ai_addr, ai->ai_addrlen) == 0) { c->fd = fd; break; }
        close(fd);
    }
    freeaddrinfo(res);
    if (c->fd < 0) return STIFFRL_ECONNECT;
    int one = 1;
    setsockopt(c->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    uint8_t hello[8 + 2 + 512];
    header(hello, MSG_HELLO, (uint32_t)(2 + token_len));
    hello[8] = (uint8_t)token_len; hello[9] = (uint8_t)(token_len >> 8);
    if (token_len) memcpy(hello + 10, token, token_len);
    int rc = send_all(c->fd, hello, 10 + token_len);
    int type; const uint8_t *p; uint32_t len;
    if (rc == 0) rc = read_frame(c, now_ns() + (int64_t)timeout_ms * 1000000, &type, &p, &len);
    if (rc == 0) {
        if (type == MSG_WELCOME) rc = parse_welcome(c, p, len);
        else if (type == MSG_ERROR) { take_error(c, p, len); rc = STIFFRL_ESERVER; }
        else rc = STIFFRL_EPROTO;
        consume(c, len);
    }
    if (rc != 0) stiffrl_close(c);
    return rc;
}

/* One request: the 8 normalised state numbers → the action index and its K0 (36, row-major).
 * No allocation. Replies to earlier (timed-out) requests are skipped. */
int stiffrl_request(stiffrl_client *c, const double state[8], int timeout_ms, int *action, double k[36]) {
    if (c->fd < 0) return STIFFRL_ECLOSED;
    uint8_t frame[8 + 68];
    uint32_t seq = ++c->seq;
    header(frame, MSG_REQUEST, 68);
    put_u32(frame + 8, seq);
    for (int i = 0; i < 8; i++) put_f64(frame + 12 + 8 * i, state[i]);
    int rc = send_all(c->fd, frame, sizeof frame);
    if (rc) return rc;
    int64_t deadline = now_ns() + (int64_t)timeout_ms * 1000000;
    for (;;) {
        int type; const uint8_t *p; uint32_t len;
        rc = read_frame(c, deadline, &type, &p, &len);
        if (rc) return rc;
        if (type == MSG_REPLY && len == 4 + 4 + 288) {
            uint32_t got = get_u32(p);
            int a = p[4];
            if (got == seq) {
                *action = a;
                for (int i = 0; i < 36; i++) k[i] = get_f64(p + 8 + 8 * i);
                consume(c, len);
                return STIFFRL_OK;
            }
            consume(c, len); /* a late reply to an earlier request */
        } else if (type == MSG_ERROR) {
            take_error(c, p, len);
            uint32_t got = len >= 4 ? get_u32(p) : 0;
            consume(c, len);
            if (got == seq || got == 0) return STIFFRL_ESERVER;
        } else {
            return STIFFRL_EPROTO;
        }
    }
}

/* K(t) of action a from K0 and its terms (t in s on the WELCOME's clock). */
void stiffrl_k_at(const stiffrl_client *c, int a, double t, double k[36]) {
    memcpy(k, c->k[a], sizeof c->k[a]);
    for (int i = 0; i < c->n_terms[a]; i++) {
        const stiffrl_term *tm = &c->terms[a][i];
        k[tm->row * 6 + tm->col] += tm->amplitude * sin(tm->omega_rad_s * t + tm->phase_rad);
    }
}

#ifndef STIFFRL_CLIENT_NO_MAIN
/* ---------------------------------------------------------------- demo program */
#include <stdlib.h>

static stiffrl_client client; /* static: the struct holds the receive buffer */

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s HOST PORT [--token-file FILE] [--bench N HZ] < states\n", argv[0]);
        return 2;
    }
    uint8_t token[513] = {0}; size_t token_len = 0;
    double bench_s = -1, bench_hz = 0;
    for (int i = 3; i < argc; i++) {
        if (!strcmp(argv[i], "--token-file") && i + 1 < argc) {
            FILE *f = fopen(argv[++i], "rb");
            if (!f) { fprintf(stderr, "error: cannot read %s\n", argv[i]); return 2; }
            token_len = fread(token, 1, 512, f);
            fclose(f);
            while (token_len && (token[token_len - 1] == '\n' || token[token_len - 1] == ' ' ||
                                 token[token_len - 1] == '\r' || token[token_len - 1] == '\t')) token_len--;
        } else if (!strcmp(argv[i], "--bench") && i + 2 < argc) {
            bench_s = atof(argv[++i]); bench_hz = atof(argv[++i]);
        } else {
            fprintf(stderr, "error: unknown argument %s\n", argv[i]); return 2;
        }
    }
    int rc = stiffrl_connect(&client, argv[1], argv[2], token, token_len, 5000);
    if (rc) {
        fprintf(stderr, "error: cannot connect to %s:%s (code %d%s%s)\n", argv[1], argv[2], rc,
                client.error_message[0] ? ": " : "", client.error_message);
        return 1;
    }
    fprintf(stderr, "connected: %d actions, agent period %g s\n", client.n_actions, client.agent_period_s);
    double state[8], k[36];
    int action;
    if (bench_s >= 0) {
        int64_t period = bench_hz > 0 ? (int64_t)(1e9 / bench_hz) : 0, next = now_ns();
        int64_t end = next + (int64_t)(bench_s * 1e9);
        for (long i = 0; now_ns() < end; i++) {
            for (int j = 0; j < 8; j++) state[j] = sin(0.37 * (double)i + j); /* varied, finite */
            if (period) {
                next += period;
                int64_t wait = next - now_ns();
                if (wait > 0) { struct timespec ts = { wait / 1000000000, wait % 1000000000 }; nanosleep(&ts, NULL); }
            }
            int64_t t0 = now_ns();
            rc = stiffrl_request(&client, state, 1000, &action, k);
            int64_t t1 = now_ns();
            if (rc) { fprintf(stderr, "error: request %ld failed (code %d)\n", i, rc); return 1; }
            printf("%.3f\n", (double)(t1 - t0) / 1e3);
        }
        stiffrl_close(&client);
        return 0;
    }
    while (1) {
        int n = 0;
        for (; n < 8; n++) if (scanf("%lf", &state[n]) != 1) break;
        if (n == 0) break;
        if (n != 8) { fprintf(stderr, "error: a state needs 8 numbers\n"); return 2; }
        rc = stiffrl_request(&client, state, 5000, &action, k);
        if (rc == STIFFRL_ESERVER) { printf("%u error %d\n", client.seq, client.error_code); continue; }
        if (rc) { fprintf(stderr, "error: request failed (code %d)\n", rc); return 1; }
        printf("%u %d", client.seq, action);
        for (int i = 0; i < 36; i++) printf(" %.17g", k[i]);
        printf("\n");
    }
    stiffrl_close(&client);
    return 0;
}
#endif

/* velg-sim: the VELG firmware ELF in simavr, its UART on a pty, the plant on its pins,
 * paced to the wall clock. Commands on stdin, one a line (replies on stdout, "sim ..."):
 *   fault NAME 0|1   a mock fault name (leak, stuck_valve, sensor_dropout, sensor_nan,
 *                    stepper_stall, missed_steps, lock_failure, comm_loss)
 *   reset | brownout an MCU reset in place (the pty stays; MCUSR says which)
 *   reset-mid-reply N  a brown-out once the firmware has sent N more bytes (a cut reply)
 *   state            the plant's true state
 *   peek ADDR N      N (<= 32) bytes of SRAM at data-space ADDR, in hex (tests read the
 *                    firmware's cap_counts through avr-nm)
 *   quit
 * simavr 1.6 pitfalls handled here (README.md): UART poll-sleep off, inputs declared
 * external, never avr_reset() inside a cycle timer (it clears them and avr->cycle). */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_time.h>

#include "bridge.h"
#include "plant.h"

#define TICK_US 1000
#define TICK_S (TICK_US / 1e6)
#define MCUSR_ADDR 0x54
#define EXTRF 0x02
#define BORF 0x04
#define PORF 0x01

static struct plant plant;
static struct bridge bridge;
static avr_t *avr;
static volatile sig_atomic_t stop_requested;
static int reset_pending;      /* an MCUSR value: the reset to do from the main loop */
static double boot_hold_s;     /* left of the bootloader's wait after a reset on open */
static double reset_on_open_s; /* 0: the port opens without a reset */
static double wall_start_s, max_lag_s;
static char stdin_buf[256];
static int stdin_len;

static double wall_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec / 1e9;
}

static void pace(void) { /* never run ahead of the wall clock */
    double ahead = wall_start_s + plant.t_s - wall_s();
    if (ahead > 0) {
        struct timespec ts = {0, (long)(ahead * 1e9)};
        nanosleep(&ts, NULL);
    } else if (-ahead > max_lag_s) {
        max_lag_s = -ahead;
    }
}

static void print_state(void) {
    printf("sim state t_s=%.3f pressure_kpa=%.3f target_kpa=%.3f carriage_steps=%d "
           "clamp_out=%d clamp_sensed=%d host_open=%d max_lag_ms=%.1f\n",
           plant.t_s, plant.pressure_kpa, plant_target_kpa(&plant), plant.carriage_steps,
           plant.clamp_out, plant.clamp_sensed, bridge.host_open, max_lag_s * 1e3);
}

static void command(char *line) {
    char name[64];
    int on;
    unsigned address, size;
    if (sscanf(line, "peek %u %u", &address, &size) == 2 && size <= 32 &&
        address + size <= avr->ramend + 1u) {
        printf("sim peek %u ", address);
        for (unsigned i = 0; i < size; i++) printf("%02x", avr->data[address + i]);
        printf("\n");
    } else if (sscanf(line, "fault %63s %d", name, &on) == 2) {
        if (plant_set_fault(&plant, name, on)) {
            printf("sim error unknown fault %s\n", name);
            return;
        }
        bridge.drop = plant.faults[F_COMM_LOSS];
        printf("sim ok fault %s %d\n", name, on != 0);
    } else if (sscanf(line, "reset-mid-reply %d", &on) == 1 && on > 0) {
        bridge.reset_after_bytes = on;
        printf("sim ok reset-mid-reply %d\n", on);
    } else if (strcmp(line, "reset") == 0) {
        reset_pending = EXTRF;
    } else if (strcmp(line, "brownout") == 0) {
        reset_pending = BORF;
    } else if (strcmp(line, "state") == 0) {
        print_state();
    } else if (strcmp(line, "quit") == 0) {
        stop_requested = 1;
    } else {
        printf("sim error unknown command '%s'\n", line);
    }
}

static void read_stdin(void) {
    for (;;) {
        ssize_t n = read(STDIN_FILENO, stdin_buf + stdin_len, sizeof stdin_buf - 1 - (size_t)stdin_len);
        if (n == 0) stop_requested = 1; /* our parent went away */
        if (n <= 0) return;
        stdin_len += (int)n;
        char *nl;
        while ((nl = memchr(stdin_buf, '\n', (size_t)stdin_len))) {
            *nl = 0;
            command(stdin_buf);
            int used = (int)(nl - stdin_buf) + 1;
            memmove(stdin_buf, nl + 1, (size_t)(stdin_len - used));
            stdin_len -= used;
        }
        if (stdin_len == (int)sizeof stdin_buf - 1) stdin_len = 0; /* an overlong line */
        fflush(stdout);
    }
}

/* Once a simulated millisecond, while the MCU runs. */
static avr_cycle_count_t tick(avr_t *a, avr_cycle_count_t when, void *param) {
    (void)a, (void)param;
    plant_step(&plant, TICK_S);
    if (bridge_poll(&bridge, TICK_S) && reset_on_open_s > 0) reset_pending = EXTRF; /* DTR */
    read_stdin();
    pace();
    return when + avr_usec_to_cycles(avr, TICK_US);
}

/* Every MCU reset (ours, or simavr's own watchdog inside avr_run) calls the io modules'
 * reset hooks: this one tells the main loop to re-attach, since the reset cleared the
 * cycle timers (the tick) and the UART flags. */
static volatile int mcu_was_reset;
static void on_mcu_reset(avr_io_t *io) {
    (void)io;
    mcu_was_reset = 1;
}
static avr_io_t reset_watch = {.kind = "velg-reset-watch", .reset = on_mcu_reset};

static void reattach(void) {
    plant_attach(&plant);
    bridge_attach(&bridge);
    avr_cycle_timer_register_usec(avr, TICK_US, tick, NULL);
    mcu_was_reset = 0;
}

static void do_reset(int cause) {
    avr_reset(avr); /* clears every cycle timer: re-attach everything */
    avr->data[MCUSR_ADDR] = (uint8_t)cause;
    reattach();
    if (cause == EXTRF && reset_on_open_s > 0) boot_hold_s = reset_on_open_s;
    printf("sim reset %s at t_s=%.3f\n", cause == BORF ? "brownout" : "external", plant.t_s);
    fflush(stdout);
}

static void hold_in_bootloader(void) { /* the MCU waits in its bootloader: no firmware */
    plant_step(&plant, TICK_S);
    bridge_discard_input(&bridge);
    read_stdin();
    boot_hold_s -= TICK_S;
    pace();
}

/* simavr usleeps through the MCU's sleep itself (many short, late usleeps): the harness
 * paces to the wall clock instead, once a millisecond. */
static void no_sleep(avr_t *a, avr_cycle_count_t how_long) { (void)a, (void)how_long; }

static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

static int usage(const char *argv0) {
    fprintf(stderr,
            "usage: %s [--elf velg.elf] [--link PATH] [--reset-on-open-ms N] [--tau-s S]\n"
            "          [--leak-rate-per-s K] [--engage-time-s S] [--initial-position-mm MM]\n",
            argv0);
    return 2;
}

/* An option's value: a finite number in [lo, hi], or exit 2 naming the value and the limits. */
static double number(const char *option, const char *text, double lo, double hi) {
    char *end;
    double v = strtod(text, &end);
    if (end == text || *end || !(v >= lo && v <= hi)) {
        fprintf(stderr, "velg-sim: %s '%s' must be a number in [%g, %g]\n", option, text, lo, hi);
        exit(2);
    }
    return v;
}

int main(int argc, char **argv) {
    struct plant_config cfg = {.tau_s = 0.15, .slew_kpa_per_s = 600.0, .supply_kpa = 200.0,
                               .leak_rate_per_s = 8.0, .engage_time_s = 0.15,
                               .initial_position_mm = 4.0, .travel_mm = 90.0,
                               .steps_per_mm = 80.0, .missed_step_fraction = 0.25};
    const char *elf = "velg.elf", *link = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!v) return usage(argv[0]);
        i++;
        if (!strcmp(a, "--elf")) elf = v;
        else if (!strcmp(a, "--link")) link = v;
        else if (!strcmp(a, "--reset-on-open-ms")) reset_on_open_s = number(a, v, 0, 1e4) / 1e3;
        else if (!strcmp(a, "--tau-s")) cfg.tau_s = number(a, v, 1e-3, 100);
        else if (!strcmp(a, "--leak-rate-per-s")) cfg.leak_rate_per_s = number(a, v, 0, 1e3);
        else if (!strcmp(a, "--engage-time-s")) cfg.engage_time_s = number(a, v, 0, 10);
        else if (!strcmp(a, "--initial-position-mm"))
            cfg.initial_position_mm = number(a, v, 0, cfg.travel_mm);
        else return usage(argv[0]);
    }
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf, &fw)) {
        fprintf(stderr, "velg-sim: cannot read firmware %s\n", elf);
        return 1;
    }
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) return 1;
    avr_init(avr);
    fw.frequency = 16000000;
    avr_load_firmware(avr, &fw);
    avr->log = LOG_WARNING;
    avr->sleep = no_sleep;
    avr_register_io(avr, &reset_watch);
    plant_init(&plant, avr, &cfg);
    if (bridge_open(&bridge, avr, link)) {
        fprintf(stderr, "velg-sim: cannot open a pty or link %s: %s\n", link ? link : "", strerror(errno));
        return 1;
    }
    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    fcntl(STDIN_FILENO, F_SETFL, fcntl(STDIN_FILENO, F_GETFL) | O_NONBLOCK);
    avr->data[MCUSR_ADDR] = PORF;
    avr_cycle_timer_register_usec(avr, TICK_US, tick, NULL);
    wall_start_s = wall_s();
    printf("sim ready pty=%s link=%s\n", bridge.slave_path, link ? link : "");
    fflush(stdout);
    int state = cpu_Running;
    while (!stop_requested) {
        if (mcu_was_reset) { /* simavr reset the MCU itself: its watchdog fired */
            printf("sim reset watchdog at t_s=%.3f\n", plant.t_s);
            fflush(stdout);
            reattach();
        }
        if (bridge.reset_request) {
            bridge.reset_request = 0;
            reset_pending = BORF;
        }
        if (reset_pending) {
            do_reset(reset_pending);
            reset_pending = 0;
        } else if (boot_hold_s > 0) {
            hold_in_bootloader();
        } else {
            state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed) break;
        }
    }
    printf("sim stopped t_s=%.3f max_lag_ms=%.1f state=%d\n", plant.t_s, max_lag_s * 1e3, state);
    if (link) unlink(link);
    return state == cpu_Crashed ? 1 : 0;
}

/* UART <-> pty, single-threaded (no uart_pty part: no extra thread, no tap pty). Host
 * bytes reach the UART at the wire rate, so its 64-byte FIFO never overflows; the UART's
 * output goes straight to the master. While nobody holds the slave, read() gives EIO:
 * that is how the board sees the host open the port (an Uno resets on DTR then). */
#define _GNU_SOURCE
#include "bridge.h"

#include <avr_uart.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#define WIRE_BYTES_PER_S (115200.0 / 10.0) /* 8N1: ten bits a byte */
#define MAX_CREDIT_BYTES 16.0

static void on_output(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    struct bridge *b = param;
    uint8_t byte = (uint8_t)value;
    if (b->reset_after_bytes > 0 && --b->reset_after_bytes == 0) b->reset_request = 1;
    if (b->drop || !b->host_open) return; /* a closed port: the bytes go nowhere */
    if (write(b->master, &byte, 1) < 0 && errno != EAGAIN) b->host_open = 0;
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    ((struct bridge *)param)->xoff = value != 0; /* raised with 0 or 1 on every byte */
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    if (value) ((struct bridge *)param)->xoff = 0;
}

void bridge_attach(struct bridge *b) {
    uint32_t flags = 0;
    avr_ioctl(b->avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_POLL_SLEEP | AVR_UART_FLAG_STDIO); /* see README */
    avr_ioctl(b->avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    b->xoff = 0;
}

int bridge_open(struct bridge *b, avr_t *avr, const char *link) {
    memset(b, 0, sizeof *b);
    b->avr = avr;
    b->master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (b->master < 0 || grantpt(b->master) || unlockpt(b->master)) return -1;
    snprintf(b->slave_path, sizeof b->slave_path, "%s", ptsname(b->master));
    int slave = open(b->slave_path, O_RDWR | O_NOCTTY);
    if (slave < 0) return -1;
    struct termios t;
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    cfsetspeed(&t, B115200);
    tcsetattr(slave, TCSANOW, &t);
    close(slave); /* not held: read() gives EIO until the host opens it */
    if (link) {
        char tmp[512];
        snprintf(tmp, sizeof tmp, "%s.tmp", link);
        unlink(tmp);
        if (symlink(b->slave_path, tmp) || rename(tmp, link)) return -1;
    }
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            on_output, b);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                            on_xoff, b);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                            on_xon, b);
    bridge_attach(b);
    return 0;
}

static int read_host(struct bridge *b) { /* 1: the host has just opened the port */
    int opened = 0;
    while (b->pending_len < (int)sizeof b->pending) {
        ssize_t n = read(b->master, b->pending + b->pending_len,
                         sizeof b->pending - (size_t)b->pending_len);
        if (n > 0) {
            opened |= !b->host_open;
            b->host_open = 1;
            if (b->drop) continue; /* comm_loss: swallowed */
            b->pending_len += (int)n;
            continue;
        }
        if (n < 0 && errno == EAGAIN) {
            opened |= !b->host_open;
            b->host_open = 1;
        } else {
            b->host_open = 0; /* EIO: nobody holds the slave */
        }
        break;
    }
    return opened;
}

int bridge_poll(struct bridge *b, double dt_s) {
    int opened = read_host(b);
    b->credit_bytes += dt_s * WIRE_BYTES_PER_S;
    if (b->credit_bytes > MAX_CREDIT_BYTES) b->credit_bytes = MAX_CREDIT_BYTES;
    int fed = 0;
    avr_irq_t *in = avr_io_getirq(b->avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    while (fed < b->pending_len && b->credit_bytes >= 1.0 && !b->xoff) {
        avr_raise_irq(in, b->pending[fed++]);
        b->credit_bytes -= 1.0;
    }
    memmove(b->pending, b->pending + fed, (size_t)(b->pending_len - fed));
    b->pending_len -= fed;
    return opened;
}

void bridge_discard_input(struct bridge *b) {
    read_host(b);
    b->pending_len = 0;
}

/* The firmware's UART on a pseudo-terminal, polled from the simulation loop. */
#ifndef VELG_SIM_BRIDGE_H
#define VELG_SIM_BRIDGE_H

#include <sim_avr.h>
#include <stdint.h>

struct bridge {
    avr_t *avr;
    int master;           /* pty master, non-blocking */
    char slave_path[128];
    int host_open;        /* someone holds the slave (read() does not give EIO) */
    int xoff;             /* the UART's input FIFO is full */
    double credit_bytes;  /* wire time: bytes the line could have carried by now */
    int drop;             /* comm_loss: nothing crosses the line */
    int reset_after_bytes; /* > 0: ask for a reset once this many more bytes went out */
    int reset_request;    /* set by the output path; the main loop resets the MCU */
    uint8_t pending[256]; /* read from the host, not yet fed to the UART */
    int pending_len;
};

int bridge_open(struct bridge *b, avr_t *avr, const char *link);
void bridge_attach(struct bridge *b); /* (again after every MCU reset) */
/* Once a simulated millisecond: returns 1 when the host has just opened the port. */
int bridge_poll(struct bridge *b, double dt_s);
void bridge_discard_input(struct bridge *b);

#endif

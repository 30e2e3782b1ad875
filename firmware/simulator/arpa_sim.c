/*
 * arpa_sim: runs the ARPA arm firmware (an atmega2560 ELF) in simavr at 16 MHz, with UART0 on a fresh
 * pseudo-terminal and a log of every servo pulse, so tests and lessons can talk to the real compiled
 * firmware with pyserial and check what it sends to the servos.
 *
 *   arpa_sim [-l pulses.log] [-c clock.bin] [-r] [-w] firmware.elf
 *
 *   stdout     first line "PTY <path>": open <path> with pyserial (any baud rate; the pty ignores it)
 *   -l FILE    pulse log, one line per pulse: "<pin> <rise_cycle> <width_cycles>" (16 cycles = 1 us);
 *              '#' lines are comments. Pins logged: Mega D2..D13.
 *   -c FILE    8-byte file holding the simulated CPU cycle count (little-endian uint64, via mmap),
 *              updated every 50 simulated us: the simulated clock for the host
 *   -r         throttle to real time (otherwise it runs as fast as it can, about 2-4x real time)
 *   -w         exit when stdin reaches end of file (the parent died or closed the pipe)
 * It stops on SIGTERM or SIGINT. Build: see firmware/Makefile (links libsimavr, GPL-3).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"

#define CPU_HZ 16000000UL
#define POLL_US 50

typedef struct {
	int pin;       /* Arduino Mega pin number */
	char port;     /* AVR port letter */
	int bit;
	int high;
	avr_cycle_count_t rise;
} servo_pin_t;

/* Arduino Mega pins 2..13 (variants/mega/pins_arduino.h). */
static servo_pin_t pins[] = {
	{2, 'E', 4, 0, 0},  {3, 'E', 5, 0, 0},  {4, 'G', 5, 0, 0},  {5, 'E', 3, 0, 0},
	{6, 'H', 3, 0, 0},  {7, 'H', 4, 0, 0},  {8, 'H', 5, 0, 0},  {9, 'H', 6, 0, 0},
	{10, 'B', 4, 0, 0}, {11, 'B', 5, 0, 0}, {12, 'B', 6, 0, 0}, {13, 'B', 7, 0, 0},
};
#define N_PINS (sizeof(pins) / sizeof(pins[0]))

static avr_t *avr;
static FILE *pulse_log;
static volatile uint64_t *clock_word;
static int pty_master = -1;
static avr_irq_t *uart_in;
static int uart_xon = 1;
static uint8_t in_buf[256];
static size_t in_len, in_pos;
static int realtime, watch_stdin;
static struct timespec wall_start;
static unsigned poll_count;
static volatile sig_atomic_t stop_requested;

static void on_signal(int sig) {
	(void)sig;
	stop_requested = 1;
}

static void pin_changed(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	servo_pin_t *p = param;
	if (value && !p->high) {
		p->rise = avr->cycle;
	} else if (!value && p->high && pulse_log) {
		fprintf(pulse_log, "%d %llu %llu\n", p->pin, (unsigned long long)p->rise,
		        (unsigned long long)(avr->cycle - p->rise));
	}
	p->high = value != 0;
}

static void uart_output(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)param;
	uint8_t byte = (uint8_t)value;
	/* Non-blocking: if nobody reads and the pty fills up, bytes are lost, as on a real wire. */
	if (write(pty_master, &byte, 1) < 0 && errno != EAGAIN) {
		perror("arpa_sim: pty write");
	}
}

static void uart_xon_changed(struct avr_irq_t *irq, uint32_t value, void *param) {
	(void)irq;
	(void)value;
	uart_xon = (int)(intptr_t)param;
}

static double elapsed_wall_s(void) {
	struct timespec now;
	clock_gettime(CLOCK_MONOTONIC, &now);
	return (double)(now.tv_sec - wall_start.tv_sec) + 1e-9 * (double)(now.tv_nsec - wall_start.tv_nsec);
}

/* Every 50 simulated us: feed host bytes to UART0 while it has room, publish the clock, throttle. */
static avr_cycle_count_t poll_host(avr_t *a, avr_cycle_count_t when, void *param) {
	(void)param;
	while (uart_xon) {
		if (in_pos == in_len) {
			ssize_t n = read(pty_master, in_buf, sizeof(in_buf));
			if (n <= 0) {
				break;
			}
			in_len = (size_t)n;
			in_pos = 0;
		}
		avr_raise_irq(uart_in, in_buf[in_pos++]);
	}
	if (clock_word) {
		*clock_word = a->cycle;
	}
	if (++poll_count % 200 == 0) { /* every 10 simulated ms */
		if (pulse_log) {
			fflush(pulse_log);
		}
		if (watch_stdin) {
			struct pollfd pfd = {0, POLLIN, 0};
			char c;
			if (poll(&pfd, 1, 0) > 0 && (read(0, &c, 1) <= 0)) {
				stop_requested = 1;
			}
		}
	}
	if (realtime && poll_count % 20 == 0) { /* every simulated ms: wait for the wall clock */
		double ahead = (double)a->cycle / CPU_HZ - elapsed_wall_s();
		if (ahead > 0.0002) {
			struct timespec ts = {(time_t)ahead, (long)((ahead - (time_t)ahead) * 1e9)};
			nanosleep(&ts, NULL);
		}
	}
	return when + (avr_cycle_count_t)(CPU_HZ / 1000000UL * POLL_US);
}

static int open_pty(char *name, size_t len) {
	int slave;
	char path[128];
	if (openpty(&pty_master, &slave, path, NULL, NULL) < 0) {
		perror("arpa_sim: openpty");
		return -1;
	}
	struct termios t;
	tcgetattr(slave, &t);
	cfmakeraw(&t);
	tcsetattr(slave, TCSANOW, &t);
	fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
	/* The slave stays open for the whole run: the banner stays buffered until a client reads it, and
	 * a client can close and reopen the port without the master seeing a hang-up. */
	snprintf(name, len, "%s", path);
	return slave;
}

static int usage(const char *prog) {
	fprintf(stderr, "usage: %s [-l pulses.log] [-c clock.bin] [-r] [-w] firmware.elf\n", prog);
	return 2;
}

int main(int argc, char **argv) {
	const char *log_path = NULL, *clock_path = NULL;
	int opt;
	while ((opt = getopt(argc, argv, "l:c:rwh")) != -1) {
		switch (opt) {
		case 'l': log_path = optarg; break;
		case 'c': clock_path = optarg; break;
		case 'r': realtime = 1; break;
		case 'w': watch_stdin = 1; break;
		default: return usage(argv[0]);
		}
	}
	if (optind != argc - 1) {
		return usage(argv[0]);
	}
	const char *elf_path = argv[optind];

	elf_firmware_t fw;
	memset(&fw, 0, sizeof(fw));
	if (access(elf_path, R_OK) != 0 || elf_read_firmware(elf_path, &fw) != 0) {
		fprintf(stderr, "arpa_sim: cannot read firmware ELF %s\n", elf_path);
		return 1;
	}
	strcpy(fw.mmcu, "atmega2560");
	fw.frequency = CPU_HZ; /* without this the UART runs at the wrong speed */
	avr = avr_make_mcu_by_name(fw.mmcu);
	if (!avr) {
		fprintf(stderr, "arpa_sim: simavr does not know the atmega2560\n");
		return 1;
	}
	avr_init(avr);
	avr_load_firmware(avr, &fw);
	avr->frequency = CPU_HZ;
	avr->log = LOG_ERROR;
	/* simavr 1.6 polls level-triggered external interrupts almost every cycle, even masked, which
	 * halves the speed once D2/D3 (INT4/INT5) toggle; the firmware uses none of them. */
	for (uint8_t i = 0; i < 8; i++) {
		avr_extint_set_strict_lvl_trig(avr, i, 0);
	}

	if (log_path) {
		pulse_log = fopen(log_path, "w");
		if (!pulse_log) {
			perror("arpa_sim: pulse log");
			return 1;
		}
		fprintf(pulse_log, "# arpa_sim pulse log: pin rise_cycle width_cycles; cpu_hz %lu\n", CPU_HZ);
	}
	if (clock_path) {
		int fd = open(clock_path, O_RDWR | O_CREAT | O_TRUNC, 0644);
		if (fd < 0 || ftruncate(fd, 8) != 0) {
			perror("arpa_sim: clock file");
			return 1;
		}
		void *m = mmap(NULL, 8, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
		if (m == MAP_FAILED) {
			perror("arpa_sim: mmap clock");
			return 1;
		}
		clock_word = m;
		close(fd);
	}

	for (size_t i = 0; i < N_PINS; i++) {
		avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(pins[i].port), pins[i].bit);
		avr_irq_register_notify(irq, pin_changed, &pins[i]);
	}

	char pty_name[128];
	int slave = open_pty(pty_name, sizeof(pty_name));
	if (slave < 0) {
		return 1;
	}
	uint32_t flags = 0;
	avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
	flags &= ~AVR_UART_FLAG_STDIO; /* no echo of the firmware's output on our stdout */
	avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
	uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_output,
	                        NULL);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
	                        uart_xon_changed, (void *)(intptr_t)1);
	avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
	                        uart_xon_changed, (void *)(intptr_t)0);
	avr_cycle_timer_register_usec(avr, POLL_US, poll_host, NULL);

	struct sigaction sa;
	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGINT, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);

	printf("PTY %s\n", pty_name);
	fflush(stdout);
	int devnull = open("/dev/null", O_WRONLY); /* libsimavr chats on stdout; the parent reads one line */
	if (devnull >= 0) {
		dup2(devnull, 1);
		close(devnull);
	}
	clock_gettime(CLOCK_MONOTONIC, &wall_start);

	int state = cpu_Running;
	while (!stop_requested && state != cpu_Done && state != cpu_Crashed) {
		state = avr_run(avr);
	}
	if (pulse_log) {
		fclose(pulse_log);
	}
	close(slave);
	close(pty_master);
	avr_terminate(avr);
	if (state == cpu_Crashed) {
		fprintf(stderr, "arpa_sim: the simulated CPU crashed\n");
		return 3;
	}
	return 0;
}

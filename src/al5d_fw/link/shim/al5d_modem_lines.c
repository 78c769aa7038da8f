/*
 * al5d_modem_lines: an LD_PRELOAD library that gives pseudo-terminals modem lines.
 *
 * A pty has no modem lines: ioctl(TIOCMGET / TIOCMSET / TIOCMBIS / TIOCMBIC) fails with
 * ENOTTY (or EINVAL), and Mono's System.IO.Ports.SerialPort.Open gives up on that
 * ("Inappropriate ioctl for device"). This library wraps ioctl. Only where the real call
 * fails that way on a terminal does it answer those four requests itself:
 *   - DTR and RTS read back as the program last set them (both on at first);
 *   - DSR, CTS and CD always read on, as a null-modem cable to a ready board gives.
 * Every other call, and every call the real ioctl answers, is passed through unchanged.
 *
 * Build: cc -O2 -fPIC -shared -Wall -o libal5d_modem_lines.so al5d_modem_lines.c -ldl
 * (al5d-fw builds it on first use: al5d_fw.link.shim).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#define MAX_FDS 1024

typedef int (*ioctl_fn)(int, unsigned long, ...);

static ioctl_fn real_ioctl;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int lines_set[MAX_FDS]; /* DTR | RTS as set, per descriptor; 0: never set */
static int lines_known[MAX_FDS];

static ioctl_fn next_ioctl(void)
{
    if (real_ioctl == NULL)
        real_ioctl = (ioctl_fn)dlsym(RTLD_NEXT, "ioctl");
    return real_ioctl;
}

static int is_modem_request(unsigned long request)
{
    return request == TIOCMGET || request == TIOCMSET || request == TIOCMBIS
        || request == TIOCMBIC;
}

static int output_lines(int fd)
{
    if (fd < 0 || fd >= MAX_FDS || !lines_known[fd])
        return TIOCM_DTR | TIOCM_RTS;
    return lines_set[fd];
}

static void set_output_lines(int fd, int lines)
{
    if (fd < 0 || fd >= MAX_FDS)
        return;
    lines_set[fd] = lines & (TIOCM_DTR | TIOCM_RTS);
    lines_known[fd] = 1;
}

/* The emulated answer to a modem-line request on a terminal without modem lines. */
static int emulate(int fd, unsigned long request, int *arg)
{
    int lines;

    if (arg == NULL) {
        errno = EFAULT;
        return -1;
    }
    pthread_mutex_lock(&lock);
    lines = output_lines(fd);
    if (request == TIOCMGET)
        *arg = lines | TIOCM_DSR | TIOCM_CTS | TIOCM_CD;
    else if (request == TIOCMSET)
        set_output_lines(fd, *arg);
    else if (request == TIOCMBIS)
        set_output_lines(fd, lines | *arg);
    else
        set_output_lines(fd, lines & ~*arg);
    pthread_mutex_unlock(&lock);
    return 0;
}

int ioctl(int fd, unsigned long request, ...)
{
    va_list args;
    void *arg;
    int result;
    int saved;
    ioctl_fn next = next_ioctl();

    va_start(args, request);
    arg = va_arg(args, void *);
    va_end(args);
    if (next == NULL) {
        errno = ENOSYS;
        return -1;
    }
    result = next(fd, request, arg);
    if (result == 0 || !is_modem_request(request))
        return result;
    saved = errno;
    if ((saved == ENOTTY || saved == EINVAL) && isatty(fd))
        return emulate(fd, request, (int *)arg);
    errno = saved;
    return result;
}

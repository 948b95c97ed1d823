/* Minimal ARM semihosting (bkpt 0xAB) for the processor-in-the-loop firmware:
 * write to the host's stdout and exit with a status. Test code, not part of
 * the generated library. */
#ifndef MAGLEV_SEMIHOST_H
#define MAGLEV_SEMIHOST_H

#include <stdint.h>

/* write a NUL-terminated string to the host's stdout */
void sh_puts(const char *s);
/* line buffer helpers: append text / hex words, then sh_flush() writes the line */
void sh_text(const char *s);
void sh_hex32(uint32_t v);
void sh_hex64(uint64_t v);
void sh_dec(long v);
void sh_flush(void);
/* terminate QEMU: status 0 -> exit code 0, anything else -> exit code 1 */
void sh_exit(int status) __attribute__((noreturn));

#endif /* MAGLEV_SEMIHOST_H */

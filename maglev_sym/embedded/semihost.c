/* Minimal ARM semihosting for the processor-in-the-loop firmware; see semihost.h. */
#include "semihost.h"

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026
#define ADP_STOPPED_RUNTIME_ERROR 0x20023

static int sh_call(int op, const void *arg)
{
  register int r0 __asm__("r0") = op;
  register const void *r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void sh_puts(const char *s)
{
  (void)sh_call(SYS_WRITE0, s);
}

static char line[512];
static unsigned int pos;

void sh_text(const char *s)
{
  while (*s != '\0' && pos < sizeof line - 2u) {
    line[pos++] = *s++;
  }
}

static void sh_hex(uint64_t v, int digits)
{
  static const char hex[] = "0123456789abcdef";
  int i;
  for (i = digits - 1; i >= 0 && pos < sizeof line - 2u; --i) {
    line[pos++] = hex[(v >> (4 * i)) & 0xfu];
  }
}

void sh_hex32(uint32_t v)
{
  sh_text(" ");
  sh_hex(v, 8);
}

void sh_hex64(uint64_t v)
{
  sh_text(" ");
  sh_hex(v, 16);
}

void sh_dec(long v)
{
  char buf[24];
  int n = 0;
  unsigned long m = (v < 0) ? (unsigned long)(-(v + 1)) + 1ul : (unsigned long)v;
  sh_text(" ");
  if (v < 0) {
    sh_text("-");
  }
  do {
    buf[n++] = (char)('0' + (int)(m % 10ul));
    m /= 10ul;
  } while (m != 0ul && n < 23);
  while (n > 0) {
    char c[2];
    c[0] = buf[--n];
    c[1] = '\0';
    sh_text(c);
  }
}

void sh_flush(void)
{
  line[pos++] = '\n';
  line[pos] = '\0';
  sh_puts(line);
  pos = 0;
}

void sh_exit(int status)
{
  (void)sh_call(SYS_EXIT, (const void *)(uintptr_t)(status == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                                : ADP_STOPPED_RUNTIME_ERROR));
  for (;;) {
  }
}

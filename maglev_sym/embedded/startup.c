/* Cortex-M startup of the processor-in-the-loop firmware (QEMU mps2-an385/386):
 * vector table, reset handler (copy .data, clear .bss, enable the FPU when
 * built for it), fault handlers that report through semihosting. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void Reset_Handler(void);
void Fault_Handler(void);

__attribute__((section(".isr_vector"), used))
static void (*const vectors[16])(void) = {
  (void (*)(void))(uintptr_t)&_estack, /* initial SP */
  Reset_Handler,
  Fault_Handler, /* NMI */
  Fault_Handler, /* HardFault */
  Fault_Handler, /* MemManage */
  Fault_Handler, /* BusFault */
  Fault_Handler, /* UsageFault */
  0, 0, 0, 0,
  Fault_Handler, /* SVCall */
  Fault_Handler, /* DebugMonitor */
  0,
  Fault_Handler, /* PendSV */
  Fault_Handler, /* SysTick */
};

void Fault_Handler(void)
{
  sh_puts("FAULT: processor exception\n");
  sh_exit(1);
}

void Reset_Handler(void)
{
  uint32_t *src = &_sidata, *dst = &_sdata;
#if defined(__ARM_FP)
  /* CPACR: full access to CP10 and CP11 (the FPU) before any FP instruction */
  *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
  __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
  while (dst < &_edata) {
    *dst++ = *src++;
  }
  for (dst = &_sbss; dst < &_ebss; ++dst) {
    *dst = 0u;
  }
  sh_exit(main());
}

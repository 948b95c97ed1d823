/* Linker script of the processor-in-the-loop firmware for QEMU's MPS2 boards
 * (mps2-an386: Cortex-M4F; mps2-an385: Cortex-M3).  Both map 4 MiB of ZBT SSRAM
 * at 0x00000000 (code, read-only data, the vector table) and 4 MiB at
 * 0x20000000 (data, bss, stack).  QEMU loads the ELF segments at their load
 * addresses; the reset handler copies .data and clears .bss. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 0x10000; /* 64 KiB, painted by the stack probe */

SECTIONS
{
  /* The PIL run's recorded tables (pil_data.c: the host's trajectory and the per-function
   * points; test data, not the firmware under test) go to the second 4 MiB, where QEMU
   * loads them as their own ELF segment (no copy at reset): they grow with the registry
   * (about 0.2 MiB per controller) and would otherwise crowd the code out of FLASH.  This
   * statement comes first, so that .rodata.pil_* is matched here and not by .text. */
  .pil_tables :
  {
    . = ALIGN(8);
    *(.rodata.pil_*)
    . = ALIGN(8);
  } > RAM

  .text :
  {
    KEEP(*(.isr_vector))
    *(.text*)
    *(.rodata*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx :
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  _sidata = LOADADDR(.data);

  .data :
  {
    . = ALIGN(4);
    _sdata = .;
    *(.data*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    _sbss = .;
    *(.bss*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    _stack_bottom = .;
    . = . + STACK_SIZE;
    . = ALIGN(8);
    _estack = .;
  } > RAM

  /* newlib's nosys _sbrk: the heap starts after the stack (the code never allocates) */
  end = .;
  _end = .;
}

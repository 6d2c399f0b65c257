/* QEMU `mps2-an386` (Arm MPS2 with the AN386 Cortex-M4 image): 4 MiB of code SSRAM at 0,
   4 MiB of data SSRAM at 0x2000_0000. A real part (e.g. STM32F405: 1 MiB flash, 128 KiB SRAM)
   fits the sizes measured in embedded/README.md. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

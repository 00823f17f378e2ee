/* QEMU's MPS2-AN386 (hw/arm/mps2.c): ZBT SSRAM1 at 0 holds the image, as flash would; ZBT SSRAM2/3
   at 0x20000000 is the RAM. Both are 4 MiB; the image uses a few KiB of each (see README). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

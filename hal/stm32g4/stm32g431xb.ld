/* Linker script of the STM32G431xB images (NUCLEO-G431RB, B-G431B-ESC1).
 * Memory (RM0440 2.2.2 and 2.4, category 2 devices; STM32G431xB: 128 KiB flash):
 *   FLASH  0x08000000  128 KiB
 *   SRAM   0x20000000   22 KiB  = SRAM1 16 KiB (0x20000000) + SRAM2 6 KiB (0x20004000), contiguous
 *   CCM    0x10000000   10 KiB  CCM SRAM, also visible at 0x20005800 (end of SRAM2); used here at
 *                               0x10000000, where the core fetches it on the I/D buses (no wait
 *                               state: the ISR does not depend on the flash accelerator)
 * 128 KiB + (16 + 6 + 10) KiB = the device's 32 KiB of SRAM.
 * The ISR path's code (.ccmram_text: the HAL's ISR functions, the firmware's isr_adc_eoc with the
 * drive's period inlined, the fixed-point/FOC library, the reference and current-reference functions) lives in
 * CCM, copied by Reset_Handler: instruction fetch without flash wait states. The ISR's data (the
 * drive state, the law objects, the gain double buffers: .data/.bss of app.cpp) is in SRAM1,
 * which the core also reads with zero wait states at 170 MHz: CCM's 10 KiB are kept for code
 * (the H-infinity laws' ISR path needs 8.6 KiB). The control laws' own step functions run from
 * flash (ART accelerator). Read-only data (tables) stays in flash (.rodata) and is reported
 * separately from code by the size check. */

/* NV: the top two 2 KiB pages (62, 63) are the firmware's record store (hal/nv.h,
 * src/nv_stm32g4.cpp; layout in hal/stm32g4/README.md "Flash layout"), outside the image, so
 * programming a new image (openocd `program` erases only the sectors it writes) keeps the saved
 * parameters. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 124K
  NV    (r)   : ORIGIN = 0x0801F000, LENGTH = 4K
  SRAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 22K
  CCM   (rwx) : ORIGIN = 0x10000000, LENGTH = 10K
}

ENTRY(Reset_Handler)

__stack_size = 0x1000;   /* 4 KiB main stack (ISR frames included) at the top of SRAM */

SECTIONS
{
  .isr_vector : ALIGN(4)
  {
    KEEP(*(.isr_vector))
  } > FLASH

  /* CCM SRAM: ISR code and data, loaded from flash */
  .ccmram_text : ALIGN(4)
  {
    __ccm_start = .;
    *(.ccmram_text .ccmram_text.*)
    *libhinf_fw.a:*(.text .text.*)
    /* control functions on the ISR path: reference sample, scaling, current reference (21) */
    *(.text._ZN4hinf3ctl8ref_eval* .text._ZN4hinf3ctl9ref_scale* .text._ZN4hinf3ctl17current_reference*)
    /* the ISR (app.cpp: the drive's period, drive/step.h, inlined into it) and its helpers (the
     * anonymous namespace of app.cpp), the fault entry, the reference slots */
    *libhinf_fw_app*.a:app.cpp.obj(.text._ZN4hinf3app11isr_adc_eocEv .text._ZN4hinf3app12_GLOBAL__N_1*)
    *libhinf_fw_app*.a:*(.text._ZN4hinf5drive11enter_fault*)
    *libhinf_fw_app*.a:setpoint.cpp.obj(.text._ZN4hinf5drive12slot_profile*)
    /* the robust law's state update (after the compare write), the shipped design's */
    *libhinf_fw_control*.a:robust_law.cpp.obj(.text._ZN4hinf3ctl9RobustLaw6commit*)
    /* The other laws' own code (their RUN step, drive::law_step, and the robust law's step: 1.9 KiB,
     * more than CCM has left) runs from flash (ART accelerator, 4 wait states): CCM is 10 KiB. To
     * move a function into CCM add its section here. */
    . = ALIGN(4);
  } > CCM AT > FLASH

  .ccmram_data : ALIGN(4)
  {
    *(.ccmram_data .ccmram_data.*)
    . = ALIGN(4);
    __ccm_end = .;
  } > CCM AT > FLASH
  __ccm_load = LOADADDR(.ccmram_text);
  ASSERT(LOADADDR(.ccmram_data) == __ccm_load + SIZEOF(.ccmram_text), "CCM code and data are one load image")

  .ccmram_bss (NOLOAD) : ALIGN(4)
  {
    __ccm_bss_start = .;
    *(.ccmram_bss .ccmram_bss.*)
    . = ALIGN(4);
    __ccm_bss_end = .;
  } > CCM

  .text : ALIGN(4)
  {
    *(.text .text.*)
    . = ALIGN(4);
  } > FLASH

  /* constants and tables: reported as "tables" (gain tables, sin table, reference profiles) */
  .rodata : ALIGN(4)
  {
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : ALIGN(4)
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  .init_array : ALIGN(4)
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > SRAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > SRAM

  /* Link-time checks (src/bases_check.cpp): kept, so their references must resolve, but INFO,
     so not part of the image (no flash, no RAM). */
  .link_checks 0 (INFO) :
  {
    KEEP(*(.hinf_link_checks))
  }

  __nv_start = ORIGIN(NV);
  __nv_end = ORIGIN(NV) + LENGTH(NV);
  ASSERT(ORIGIN(NV) == ORIGIN(FLASH) + LENGTH(FLASH) && __nv_end == 0x08020000, "NV region: the top of the 128 KiB flash")

  __stack_top = ORIGIN(SRAM) + LENGTH(SRAM);
  ASSERT(__bss_end + __stack_size <= __stack_top, "SRAM overflow: .data + .bss + 4 KiB stack")
}

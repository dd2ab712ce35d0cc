/* Power-up of the STM32F407: the vector table, .data copied from flash, .bss zeroed, the
 * FPU's access granted (hard float), then main. */
#include <stdint.h>

#include "regs.h"

extern uint32_t _stack_top;
int main(void);
void reset_handler(void);
void systick_handler(void);
void usart1_handler(void);
void usart2_handler(void);

void reset_handler(void)
{
    cm_init_ram();
#if defined(__ARM_FP)
    SCB_CPACR |= 0xFu << 20;  /* CP10, CP11: full access to the FPU (a Cortex-M3 build has none) */
    __asm__ volatile("dsb\n isb");
#endif
    main();
    cm_halt();
}

/* 16 system exceptions, then the 82 interrupts of the F407 */
typedef void (*vector_t)(void);
__attribute__((section(".isr_vector"), used)) static const vector_t vectors[16 + 82] = {
    [0] = (vector_t)(uintptr_t)&_stack_top,
    [1] = reset_handler,
    [2] = cm_fault_entry,   /* NMI: the stacked frame to board_fault (cortexm.c) */
    [3] = cm_fault_entry,   /* HardFault */
    [4] = cm_fault_entry,   /* MemManage */
    [5] = cm_fault_entry,   /* BusFault */
    [6] = cm_fault_entry,   /* UsageFault */
    [11] = cm_halt,   /* SVCall */
    [14] = cm_halt,   /* PendSV */
    [15] = systick_handler,
    [16 + USART1_IRQ] = usart1_handler,
    [16 + USART2_IRQ] = usart2_handler,
};

/* Power-up of the SAM3X8E: the vector table (at the flash's start, 0x80000, where the boot
 * from flash maps it), .data copied, .bss zeroed, then main. */
#include <stdint.h>

#include "board.h"
#include "cortexm.h"

extern uint32_t _stack_top;
int main(void);
void reset_handler(void);

void reset_handler(void)
{
    cm_init_ram();
    SCB_VTOR = 0x00080000u;
    main();
    cm_halt();
}

/* 16 system exceptions, then the 45 peripheral interrupts (by peripheral id) */
typedef void (*vector_t)(void);
__attribute__((section(".isr_vector"), used)) static const vector_t vectors[16 + 45] = {
    [0] = (vector_t)(uintptr_t)&_stack_top,
    [1] = reset_handler,
    [2] = cm_fault_entry,  /* NMI */
    [3] = cm_fault_entry,  /* HardFault */
    [4] = cm_fault_entry,  /* MemManage */
    [5] = cm_fault_entry,  /* BusFault */
    [6] = cm_fault_entry,  /* UsageFault */
    [11] = cm_halt,           /* SVCall */
    [14] = cm_halt,           /* PendSV */
    [15] = cm_systick_handler,
    [16 + 8] = uart_handler,     /* UART: the programming port */
    [16 + 17] = usart0_handler,  /* USART0: the HC-05 */
};

/* Power-up of the SAM3X8E: the vector table (at the flash's start, 0x80000, where the boot
 * from flash maps it), .data copied, .bss zeroed, then main. */
#include <stdint.h>

#include "board.h"
#include "cortexm.h"

extern uint32_t _stack_top, _data_load, _data_start, _data_end, _bss_start, _bss_end;
int main(void);
void reset_handler(void);

static void halt(void)
{
    for (;;) {
    }
}

void reset_handler(void)
{
    const uint32_t *src = &_data_load;
    for (uint32_t *dst = &_data_start; dst < &_data_end;) *dst++ = *src++;
    for (uint32_t *dst = &_bss_start; dst < &_bss_end;) *dst++ = 0;
    SCB_VTOR = 0x00080000u;
    main();
    halt();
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
    [11] = halt,           /* SVCall */
    [14] = halt,           /* PendSV */
    [15] = cm_systick_handler,
    [16 + 8] = uart_handler,     /* UART: the programming port */
    [16 + 17] = usart0_handler,  /* USART0: the HC-05 */
};

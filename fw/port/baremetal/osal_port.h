/* Bare-metal (kernel-less) backend storage for the OSAL: one execution context, no
 * interrupts used by the runtime, so objects are plain data. */
#ifndef BEEARM_OSAL_PORT_BAREMETAL_H
#define BEEARM_OSAL_PORT_BAREMETAL_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    int unused;
} bk_osal_task_t;

typedef struct {
    int depth; /* nesting check only: there is nothing to wait for */
} bk_osal_mutex_t;

typedef struct {
    unsigned char *storage;
    size_t item_size, capacity, head, count;
} bk_osal_queue_t;

typedef struct {
    volatile uint32_t pending;
} bk_osal_event_t;

#endif

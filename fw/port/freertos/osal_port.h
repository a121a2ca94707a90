/* FreeRTOS backend storage for the OSAL objects (see beearm/osal.h).  Everything is
 * statically allocated (configSUPPORT_STATIC_ALLOCATION = 1, dynamic allocation off). */
#ifndef BEEARM_OSAL_PORT_FREERTOS_H
#define BEEARM_OSAL_PORT_FREERTOS_H

#include <stddef.h>
#include <stdint.h>

#include "FreeRTOS.h"
#include "queue.h"
#include "semphr.h"
#include "task.h"

typedef struct {
    StaticTask_t tcb;
    TaskHandle_t handle;
    StaticSemaphore_t done_buf; /* given by the task wrapper when fn returns */
    SemaphoreHandle_t done;
    void (*fn)(void *);
    void *arg;
} bk_osal_task_t;

typedef struct {
    StaticSemaphore_t buf;
    SemaphoreHandle_t handle;
} bk_osal_mutex_t;

typedef struct {
    StaticQueue_t buf;
    QueueHandle_t handle;
} bk_osal_queue_t;

typedef struct {
    /* The control tick is a direct-to-task notification (the cheapest FreeRTOS
     * primitive from an ISR); the waiting task registers itself on first wait. */
    TaskHandle_t waiter;
    volatile uint32_t early; /* signals that arrived before any task waited */
} bk_osal_event_t;

#endif

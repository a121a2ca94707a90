/* POSIX backend storage for the OSAL objects (see beearm/osal.h). */
#ifndef BEEARM_OSAL_PORT_POSIX_H
#define BEEARM_OSAL_PORT_POSIX_H

#include <pthread.h>
#include <stddef.h>
#include <stdint.h>

typedef struct {
    pthread_t thread;
    int started;
} bk_osal_task_t;

typedef struct {
    pthread_mutex_t mutex;
} bk_osal_mutex_t;

typedef struct {
    pthread_mutex_t lock;
    pthread_cond_t not_empty;
    unsigned char *storage;
    size_t item_size, capacity, head, count;
} bk_osal_queue_t;

typedef struct {
    pthread_mutex_t lock;
    pthread_cond_t cond;
    uint32_t pending;
} bk_osal_event_t;

#endif

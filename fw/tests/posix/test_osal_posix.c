/* Unit tests of the POSIX OSAL backend (fw/port/posix/osal_posix.c): the semantics the
 * runtime relies on — FIFO queues that never block the sender, counting tick events
 * that report missed ticks, absolute-deadline sleep that is never early, tasks. */
#define _GNU_SOURCE
#include <string.h>

#include "../check.h"
#include "beearm/osal.h"

static bk_osal_event_t ev;
static bk_osal_queue_t q;
static int qstore[8];
static volatile int worker_ran;

static void worker(void *arg)
{
    int n = *(int *)arg;
    for (int i = 0; i < n; i++)
        bk_osal_event_signal(&ev);
    worker_ran = 1;
}

static void test_queue(void)
{
    CHECK_EQ_INT(bk_osal_queue_init(&q, qstore, sizeof(int), 8), BK_OSAL_OK);
    CHECK_EQ_INT(bk_osal_queue_init(&q, NULL, sizeof(int), 8), BK_OSAL_EARG);
    CHECK_EQ_INT(bk_osal_queue_init(&q, qstore, sizeof(int), 8), BK_OSAL_OK);
    for (int i = 0; i < 8; i++)
        CHECK_EQ_INT(bk_osal_queue_send(&q, &i, 0), BK_OSAL_OK);
    int extra = 99;
    CHECK_EQ_INT(bk_osal_queue_send(&q, &extra, BK_OSAL_FOREVER), BK_OSAL_EFULL); /* never blocks */
    for (int i = 0; i < 8; i++) {
        int v = -1;
        CHECK_EQ_INT(bk_osal_queue_recv(&q, &v, 0), BK_OSAL_OK);
        CHECK_EQ_INT(v, i); /* FIFO */
    }
    int v;
    uint64_t t0 = bk_osal_now_ns();
    CHECK_EQ_INT(bk_osal_queue_recv(&q, &v, 20000000u), BK_OSAL_ETIMEOUT);
    CHECK(bk_osal_now_ns() - t0 >= 20000000u);
    CHECK_EQ_INT(bk_osal_queue_recv(&q, &v, 0), BK_OSAL_ETIMEOUT);
}

static void test_event_and_task(void)
{
    CHECK_EQ_INT(bk_osal_event_init(&ev), BK_OSAL_OK);
    CHECK_EQ_INT(bk_osal_event_wait(&ev, 0), BK_OSAL_ETIMEOUT);
    bk_osal_event_signal(&ev);
    bk_osal_event_signal_from_isr(&ev);
    bk_osal_event_signal(&ev);
    CHECK_EQ_INT(bk_osal_event_wait(&ev, 0), 3); /* missed ticks are counted, not merged */
    CHECK_EQ_INT(bk_osal_event_wait(&ev, 1000000u), BK_OSAL_ETIMEOUT);

    static unsigned char stack[1 << 16];
    bk_osal_task_t t;
    int n = 5;
    CHECK_EQ_INT(bk_osal_task_start(&t, "worker", worker, &n, BK_PRIO_LINK, stack, sizeof stack),
                 BK_OSAL_OK);
    int got = 0;
    while (got < 5) {
        int r = bk_osal_event_wait(&ev, 2000000000u);
        CHECK(r > 0);
        if (r <= 0)
            break;
        got += r;
    }
    CHECK_EQ_INT(got, 5);
    CHECK_EQ_INT(bk_osal_task_join(&t), BK_OSAL_OK);
    CHECK(worker_ran);
    CHECK_EQ_INT(bk_osal_task_join(&t), BK_OSAL_EARG); /* joined once only */
}

static void test_time(void)
{
    uint64_t a = bk_osal_now_ns(), b = bk_osal_now_ns();
    CHECK(b >= a); /* monotonic */
    uint64_t deadline = bk_osal_now_ns() + 5000000u;
    bk_osal_sleep_until(deadline);
    CHECK(bk_osal_now_ns() >= deadline); /* never early */
    bk_osal_sleep_until(deadline - 1000000u); /* a past deadline returns at once */
    CHECK(bk_osal_now_ns() - deadline < 100000000u);

    bk_osal_mutex_t m;
    CHECK_EQ_INT(bk_osal_mutex_init(&m), BK_OSAL_OK);
    bk_osal_mutex_lock(&m);
    bk_osal_mutex_unlock(&m);
}

int main(void)
{
    test_queue();
    test_event_and_task();
    test_time();
    return check_summary();
}

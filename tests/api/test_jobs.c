/*
 * test_jobs.c - the job runner's wait for work (srv_jobs_wake, srv_jobs_await): a job queued
 * while the runner was still looking for one, before it began to wait, is not missed; a wait
 * with nothing queued lasts until a job is queued or the server stops. Before, the runner waited
 * on the signal alone, and a job queued in that moment stayed queued until another came.
 * The server here has no database, so no runner thread: the test is the runner.
 */
#include "check.h"
#include "srv.h"
#include "srv_cache.h"

#include <pthread.h>
#include <stdbool.h>
#include <time.h>

typedef struct waiter {
    srv_server *s;
    pthread_mutex_t lock;
    bool returned, result;
} waiter;

static void *await_thread(void *p)
{
    waiter *w = p;
    const bool r = srv_jobs_await(w->s);
    pthread_mutex_lock(&w->lock);
    w->returned = true;
    w->result = r;
    pthread_mutex_unlock(&w->lock);
    return NULL;
}

static bool returned(waiter *w)
{
    pthread_mutex_lock(&w->lock);
    const bool r = w->returned;
    pthread_mutex_unlock(&w->lock);
    return r;
}

static void sleep_ms(long ms)
{
    nanosleep(&(struct timespec){ms / 1000, (ms % 1000) * 1000000L}, NULL);
}

/* Whether the waiter returns within ms milliseconds; one that does not is released (a wake-up)
 * so that the test goes on to its join. */
static bool returns_within(waiter *w, long ms)
{
    for (long t = 0; t < ms; t += 5) {
        if (returned(w))
            return true;
        sleep_ms(5);
    }
    if (returned(w))
        return true;
    srv_jobs_wake(w->s);
    return false;
}

static void start(waiter *w, srv_server *s, pthread_t *th)
{
    w->s = s;
    w->returned = w->result = false;
    pthread_create(th, NULL, await_thread, w);
}

int main(void)
{
    char why[256];
    srv_server s = {0};
    s.cache = srv_cache_open("", 4, why, sizeof why); /* no database: no runner */
    CHECK(s.cache != NULL);
    CHECK(srv_jobs_start(&s) == 0);
    CHECK(!s.jobs_running);
    waiter w;
    pthread_mutex_init(&w.lock, NULL);
    pthread_t th;

    /* a job queued before the wait began: the wait returns at once, to look again */
    srv_jobs_wake(&s);
    start(&w, &s, &th);
    CHECK(returns_within(&w, 5000));
    pthread_join(th, NULL);
    CHECK(w.result);

    /* that wake-up is used up: the next wait lasts until a job is queued */
    start(&w, &s, &th);
    sleep_ms(100);
    CHECK(!returned(&w));
    srv_jobs_wake(&s);
    CHECK(returns_within(&w, 5000));
    pthread_join(th, NULL);
    CHECK(w.result);

    /* two jobs queued before one wait: one look finds both, so one wait returns */
    srv_jobs_wake(&s);
    srv_jobs_wake(&s);
    start(&w, &s, &th);
    CHECK(returns_within(&w, 5000));
    pthread_join(th, NULL);
    start(&w, &s, &th);
    sleep_ms(100);
    CHECK(!returned(&w));

    /* a stop ends the wait: false, the runner returns */
    CHECK(srv_jobs_stop(&s, -1.0));
    CHECK(returns_within(&w, 5000));
    pthread_join(th, NULL);
    CHECK(!w.result);
    /* and a wait after the stop does not block */
    start(&w, &s, &th);
    CHECK(returns_within(&w, 5000));
    pthread_join(th, NULL);
    CHECK(!w.result);

    pthread_mutex_destroy(&w.lock);
    srv_cache_close(s.cache);
    return CHECK_DONE();
}

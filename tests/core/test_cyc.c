/*
 * test_cyc.c - built-in cycles against the official figures of cycles/README.md (UN GTR 15,
 * UNECE R83, EPA schedules, Andre 2004), statistics and resampling against hand values.
 */
#include "check.h"
#include "cyc.h"

typedef struct official {
    const char *name;
    double duration_s, distance_km, max_kmh, mean_kmh; /* max < 0: no official figure */
} official;

/* Official figures (cycles/README.md, "Official figures used"); miles at 1.609344 km. */
static const official table[] = {
    {"wltc_class3b", 1800, 83758.6 / 3600, 131.3, 46.53},
    {"wltc_class3a", 1800, 83496.9 / 3600, 131.3, 46.39},
    {"wltc_class2", 1800, 81536.9 / 3600, 123.1, 45.30},
    {"wltc_class1", 1611, 41139.6 / 3600, 64.4, 25.54},
    {"nedc", 1180, 11.007, 120.0, 33.58},
    {"udds", 1369, 7.45 * 1.609344, 56.7 * 1.609344, 19.59 * 1.609344},
    {"ftp75", 1874, 11.04 * 1.609344, 56.7 * 1.609344, 21.2 * 1.609344},
    {"hwfet", 765, 10.26 * 1.609344, 59.9 * 1.609344, 48.3 * 1.609344},
    {"us06", 600, 8.01 * 1.609344, 80.3 * 1.609344, 8.01 * 1.609344 / 600 * 3600},
    {"sc03", 600, 3.576 * 1.609344, 54.8 * 1.609344, 3.576 * 1.609344 / 600 * 3600},
    {"artemis_urban", 993, 4.874, -1, 4.874 / 993 * 3600},
    {"artemis_rural", 1082, 17.275, -1, 17.275 / 1082 * 3600},
    {"artemis_motorway_130", 1068, 28.737, -1, 28.737 / 1068 * 3600},
};

static void every_built_in_cycle_matches_its_official_figures(void)
{
    CHECK(cyc_builtin_count() == sizeof table / sizeof table[0]);
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        const cyc_trace *c = cyc_builtin_find(table[i].name);
        CHECK(c != NULL);
        if (!c)
            continue;
        cyc_stats s;
        CHECK(cyc_trace_validate(c, NULL) == EV_OK);
        cyc_stats_eval(c, &s);
        printf("  %-22s %6.0f s %8.4f km %6.2f km/h max %6.2f km/h mean\n", c->name, s.duration_s,
               s.distance_m / 1000, s.max_speed_m_s * 3.6, s.mean_speed_m_s * 3.6);
        CHECK_NEAR_REL(s.duration_s, table[i].duration_s, 0.005);
        CHECK_NEAR_REL(s.distance_m / 1000.0, table[i].distance_km, 0.005);
        if (table[i].max_kmh > 0)
            CHECK_NEAR_REL(s.max_speed_m_s * 3.6, table[i].max_kmh, 0.005);
        CHECK_NEAR_REL(s.mean_speed_m_s * 3.6, table[i].mean_kmh, 0.005);
        CHECK(c->speed_m_s[0] == 0.0 && c->speed_m_s[c->n - 1] == 0.0);
        CHECK(c->grade_rad == NULL);
    }
    CHECK(cyc_builtin_find("jc08") == NULL);
    CHECK(cyc_builtin_find(NULL) == NULL);
    CHECK(cyc_builtin_at(cyc_builtin_count()) == NULL);
}

static const double t5[] = {0, 1, 2, 3, 4};
static const double v5[] = {0, 0, 10, 10, 0};

static void statistics_of_a_hand_trace(void)
{
    const cyc_trace c = {"user", "", 5, t5, v5, NULL};
    cyc_stats s;
    cyc_stats_eval(&c, &s);
    CHECK_NEAR_ABS(s.duration_s, 4.0, 0.0);
    CHECK_NEAR_ABS(s.distance_m, 20.0, 1e-12); /* 0 + 5 + 10 + 5 m */
    CHECK_NEAR_ABS(s.max_speed_m_s, 10.0, 0.0);
    CHECK_NEAR_ABS(s.mean_speed_m_s, 5.0, 1e-12);
    CHECK_NEAR_ABS(s.idle_s, 1.0, 0.0);
    CHECK_NEAR_ABS(s.max_accel_m_s2, 10.0, 0.0);
    CHECK_NEAR_ABS(s.max_decel_m_s2, 10.0, 0.0);
}

static void resampling_to_a_finer_step_keeps_the_distance(void)
{
    const cyc_trace *w = cyc_builtin_find("wltc_class3b");
    const size_t n = cyc_resample_count(w, 0.5);
    CHECK(n == 3601);
    static double t[3601], v[3601];
    cyc_trace r;
    CHECK(cyc_resample(w, 0.5, t, v, NULL, 3601, &r, NULL) == EV_OK);
    cyc_stats a, b;
    cyc_stats_eval(w, &a);
    cyc_stats_eval(&r, &b);
    CHECK_NEAR_REL(b.distance_m, a.distance_m, 1e-12);
    CHECK_NEAR_ABS(v[3], 0.5 * (w->speed_m_s[1] + w->speed_m_s[2]), 1e-15);
    CHECK(r.grade_rad == NULL);
}

static void resampling_to_a_coarser_step_ends_on_the_last_sample(void)
{
    static const double t[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
    static const double v[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
    static const double g[] = {0, 0, 0, 0, 0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1};
    const cyc_trace c = {"user", "", 11, t, v, g};
    CHECK(cyc_resample_count(&c, 3.0) == 5); /* 0 3 6 9 10 */
    double to[5], vo[5], go[5];
    cyc_trace r;
    CHECK(cyc_resample(&c, 3.0, to, vo, go, 5, &r, NULL) == EV_OK);
    CHECK(to[4] == 10.0 && vo[4] == 10.0 && vo[1] == 3.0);
    CHECK(go[1] == 0.0 && go[2] == 0.1);
    ev_err e;
    CHECK(cyc_resample(&c, 3.0, to, vo, go, 4, &r, &e) == EV_ENOMEM);
    CHECK(cyc_resample(&c, 0.0, to, vo, go, 5, &r, &e) == EV_EINVAL);
    CHECK(cyc_resample_count(&c, 5e-6) == 0); /* 2e6 samples: more than CYC_N_MAX */
}

static void invalid_traces_are_refused_with_the_array_named(void)
{
    ev_err e;
    const double t_bad[] = {0, 1, 1, 3};
    const double v_ok[] = {0, 1, 2, 0};
    cyc_trace c = {"user", "", 4, t_bad, v_ok, NULL};
    CHECK(cyc_trace_validate(&c, &e) == EV_EINVAL);
    CHECK(strcmp(e.field, "time_s") == 0);
    const double t_ok[] = {0, 1, 2, 3};
    const double v_neg[] = {0, -1, 2, 0};
    c = (cyc_trace){"user", "", 4, t_ok, v_neg, NULL};
    CHECK(cyc_trace_validate(&c, &e) == EV_EINVAL);
    CHECK(strcmp(e.field, "speed_m_s") == 0);
    const double v_nan[] = {0, NAN, 2, 0};
    c.speed_m_s = v_nan;
    CHECK(cyc_trace_validate(&c, &e) == EV_EINVAL);
    const double g_steep[] = {0, 0, 1.0, 0};
    c = (cyc_trace){"user", "", 4, t_ok, v_ok, g_steep};
    CHECK(cyc_trace_validate(&c, &e) == EV_EINVAL);
    CHECK(strcmp(e.field, "grade_rad") == 0);
    c = (cyc_trace){"user", "", 1, t_ok, v_ok, NULL};
    CHECK(cyc_trace_validate(&c, &e) == EV_EINVAL);
}

int main(void)
{
    every_built_in_cycle_matches_its_official_figures();
    statistics_of_a_hand_trace();
    resampling_to_a_finer_step_keeps_the_distance();
    resampling_to_a_coarser_step_ends_on_the_last_sample();
    invalid_traces_are_refused_with_the_array_named();
    return CHECK_DONE();
}

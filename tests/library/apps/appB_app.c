/* A small application of the Appendix B library (tests/library/test_c_api.py):
 *
 *   appB_app VOL IPOS ISOVAL OUT_RUN OUT_STEPS
 *
 * world 1 runs to convergence in one call; world 2 one superstep per call,
 * watching the strand counts; both write their pos output. */
#include "appB.h"

#include <stdio.h>
#include <stdlib.h>

static appB_world_t *make(const char *vol, const char *ipos, double iso, int workers)
{
    appB_world_t *w = appB_new_world();
    if (!w)
        return NULL;
    appB_set_num_workers(w, (uint32_t)workers);
    appB_capture_print(w); /* the global block's report, kept by the world */
    if (appB_init_world(w) || appB_input_set_by_name_vol(w, vol) || appB_input_set_by_name_ipos(w, ipos) ||
        appB_input_set_isoval(w, iso) || appB_input_set_fStrTh(w, 0.01) || appB_input_set_tipd(w, 0.1) ||
        appB_input_set_fsEps(w, 0.05) || appB_create_strands(w)) {
        fprintf(stderr, "appB_app: %s\n", appB_get_errors(w));
        return NULL;
    }
    return w;
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: appB_app VOL IPOS ISOVAL OUT_RUN OUT_STEPS\n");
        return 2;
    }
    double iso = atof(argv[3]);
    appB_world_t *w1 = make(argv[1], argv[2], iso, 2), *w2 = make(argv[1], argv[2], iso, 1);
    if (!w1 || !w2)
        return 1;
    uint32_t steps = appB_run(w1, 0);
    if (appB_any_errors(w1) || appB_output_write_pos(w1, argv[4])) {
        fprintf(stderr, "appB_app: %s\n", appB_get_errors(w1));
        return 1;
    }
    uint32_t n = 0, most = 0;
    while (appB_num_active_strands(w2) > 0) {
        n += appB_run(w2, 1);
        if (appB_any_errors(w2))
            return 1;
        if (appB_num_strands(w2) > most)
            most = appB_num_strands(w2);
    }
    if (appB_output_write_pos(w2, argv[5]))
        return 1;
    printf("steps %u %u stable %u %u most %u\n", steps, n, appB_num_stable_strands(w1),
           appB_num_stable_strands(w2), most);
    printf("print1 %s", appB_get_print(w1));
    appB_shutdown(w1);
    appB_shutdown(w2);
    return 0;
}

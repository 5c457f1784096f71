/* A small application of the Fig. 2 library (tests/library/test_c_api.py).
 *
 *   fig2_app render VOL RES OUT_A OUT_B RAW_A   two worlds, interleaved: A renders the
 *                                               test camera at RES, B at RES/2 from another
 *                                               eye; A's output also copied to memory (RAW_A)
 *   fig2_app errors VOL                         bad inputs are reported, the world goes on
 *   fig2_app cycles N                           N create/run/destroy cycles; RSS before/after
 */
#include "fig2.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(fig2_world_t *w, const char *what)
{
    fprintf(stderr, "fig2_app: %s: %s\n", what, fig2_get_errors(w));
    return 1;
}

static int set_camera(fig2_world_t *w, const fig2_real_t eye[3], int res)
{
    if (fig2_input_set_camEye(w, eye) || fig2_input_set_camDepth(w, 3) || fig2_input_set_camFOV(w, 12) ||
        fig2_input_set_imgRes(w, res) || fig2_input_set_rayStep(w, 0.01f) || fig2_input_set_thick(w, 0.03f) ||
        fig2_input_set_v0(w, 0.3f))
        return fail(w, "inputs");
    return 0;
}

static int render(const char *vol, int res, const char *out_a, const char *out_b, const char *raw_a)
{
    const fig2_real_t eye_a[3] = {4, 6, 6}, eye_b[3] = {-6, 4, 5};
    fig2_world_t *a = fig2_new_world(), *b = fig2_new_world();
    if (!a || !b)
        return 1;
    fig2_set_num_workers(a, 2);
    fig2_set_num_workers(b, 1);
    if (fig2_init_world(a) || fig2_init_world(b))
        return fail(a, "init");
    if (set_camera(a, eye_a, res) || set_camera(b, eye_b, res / 2))
        return 1;
    if (fig2_input_set_by_name_vol(a, vol) || fig2_input_set_by_name_vol(b, vol))
        return fail(a, "vol");
    if (fig2_create_strands(a) || fig2_create_strands(b))
        return fail(a, "create");
    /* interleave: half of A, all of B, the rest of A */
    uint32_t sa = fig2_run(a, 50);
    uint32_t sb = fig2_run(b, 0);
    sa += fig2_run(a, 0);
    if (fig2_any_errors(a) || fig2_any_errors(b))
        return fail(a, "run");
    printf("steps %u %u strands %u %u stable %u active %u workers %u\n", sa, sb, fig2_num_strands(a),
           fig2_num_strands(b), fig2_num_stable_strands(a), fig2_num_active_strands(a), fig2_get_num_workers(a));
    if (fig2_output_write_rgba(a, out_a) || fig2_output_write_rgba(b, out_b))
        return fail(a, "write");
    uint32_t sizes[8];
    int na = fig2_output_shape_rgba(a, sizes);
    size_t n = 1;
    printf("axes %d:", na);
    for (int k = 0; k < na; k++)
        printf(" %u", sizes[k]), n *= sizes[k];
    printf("\n");
    fig2_real_t *buf = malloc(n * sizeof *buf);
    if (!buf || fig2_output_get_rgba(a, buf))
        return fail(a, "get");
    FILE *f = fopen(raw_a, "wb");
    if (!f || fwrite(buf, sizeof *buf, n, f) != n || fclose(f))
        return 1;
    free(buf);
    fig2_shutdown(a);
    fig2_shutdown(b);
    return 0;
}

static int errors(const char *vol)
{
    const fig2_real_t eye[3] = {4, 6, 6};
    fig2_world_t *w = fig2_new_world();
    if (!w || fig2_init_world(w))
        return 1;
    if (!fig2_create_strands(w))
        return 1;
    printf("missing: %s\n", fig2_get_errors(w));
    if (!fig2_input_set_by_name_vol(w, "no-such-file.nrrd"))
        return 1;
    printf("bad file: %s\n", fig2_get_errors(w));
    const uint32_t sizes[3] = {2, 2, 2};
    const fig2_real_t data[8] = {0};
    const double singular[9] = {1, 0, 0, 1, 0, 0, 0, 0, 1};
    if (!fig2_input_set_vol(w, sizes, data, NULL, singular))
        return 1;
    printf("bad frame: %s\n", fig2_get_errors(w));
    if (set_camera(w, eye, 8) || fig2_input_set_by_name_vol(w, vol) || fig2_create_strands(w))
        return fail(w, "recover");
    fig2_run(w, 0);
    if (fig2_any_errors(w))
        return fail(w, "run");
    printf("recovered: %u stable\n", fig2_num_stable_strands(w));
    fig2_shutdown(w);
    return 0;
}

static long rss_kib(void)
{
    long pages = 0, resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f || fscanf(f, "%ld %ld", &pages, &resident) != 2)
        resident = -1;
    if (f)
        fclose(f);
    return resident * 4;
}

static int cycle(void)
{
    const fig2_real_t eye[3] = {4, 6, 6};
    const uint32_t sizes[3] = {6, 6, 6};
    fig2_real_t data[216];
    for (int k = 0; k < 216; k++)
        data[k] = (fig2_real_t)(k % 7) * 0.1f;
    const double origin[3] = {-1, -1, -1}, dirs[9] = {0.4, 0, 0, 0, 0.4, 0, 0, 0, 0.4};
    fig2_world_t *w = fig2_new_world();
    fig2_set_num_workers(w, 2);
    if (!w || fig2_init_world(w) || set_camera(w, eye, 3) || fig2_input_set_vol(w, sizes, data, origin, dirs))
        return 1;
    fig2_run(w, 0);
    int bad = fig2_any_errors(w) || fig2_num_stable_strands(w) != 9;
    fig2_shutdown(w);
    return bad;
}

int main(int argc, char **argv)
{
    if (argc == 7 && strcmp(argv[1], "render") == 0)
        return render(argv[2], atoi(argv[3]), argv[4], argv[5], argv[6]);
    if (argc == 3 && strcmp(argv[1], "errors") == 0)
        return errors(argv[2]);
    if (argc == 3 && strcmp(argv[1], "cycles") == 0) {
        int n = atoi(argv[2]);
        for (int k = 0; k < 100; k++)
            if (cycle())
                return 1;
        long before = rss_kib();
        for (int k = 0; k < n; k++)
            if (cycle())
                return 1;
        printf("rss %ld %ld\n", before, rss_kib());
        return 0;
    }
    fprintf(stderr, "usage: fig2_app render VOL RES OUT_A OUT_B RAW_A | errors VOL | cycles N\n");
    return 2;
}

/* DCC_LANES strands at a time (dcc/codegen_c/lanes.py): each lane holds one
 * strand until it stabilizes, dies or reaches the step limit; then its state
 * goes back and the lane takes the next active strand of the block, in order.
 * A run-time error stops its strand's lane and every lane of a later strand;
 * the lanes of earlier strands run on (one strand at a time, they would have
 * finished first), so the block reports the error of its lowest failing
 * strand, as one strand at a time does (dcc_fail). */
DCC_FN void dcc_run_block_lanes(dcc_ctx *X, uint32_t begin, uint32_t end, uint32_t limit)
{
    const dcc_globals_t *G = X->G;
    if (!dcc_lanes_ok(G)) {
        dcc_run_block(X, begin, end, limit);
        return;
    }
    dcc_strand_t *S = X->out;
    uint8_t *status = X->status;
    dcc_lanes_t L;
    memset(&L, 0, sizeof L);
    uint32_t id[DCC_LANES] = {0}, steps[DCC_LANES] = {0}, fail_id = UINT32_MAX;
    dcc_lm live = dcc_splat_b(0);
    uint32_t next = begin;
    for (;;) {
        int nlive = 0;
        for (int l = 0; l < DCC_LANES; l++) {
            if (!live[l]) {
                while (next < end && status[next] != DCC_ST_ACTIVE) next++;
                if (next < end && !X->failed) {
                    id[l] = next++;
                    steps[l] = 0;
                    dcc_lanes_put(&L, l, &S[id[l]]);
                    live[l] = -1;
                }
            }
            nlive += live[l] != 0;
        }
        if (nlive == 0) break;
        X->self = id[0];
        dcc_li rs = dcc_splat_i(DCC_ACTIVE);
        dcc_lm fl = dcc_splat_b(0);
        uint32_t n = 0;
        for (;;) {
            rs = dcc_strand_update_lanes(G, &L, X, live, id, &fl);
            n++;
            if (dcc_any(fl) || dcc_any(live & __builtin_convertvector(rs != dcc_splat_i(DCC_ACTIVE), dcc_lm)))
                break;
            if (limit != 0) {
                int full = 0;
                for (int l = 0; l < DCC_LANES; l++) full |= live[l] && steps[l] + n >= limit;
                if (full) break;
            }
        }
        for (int l = 0; l < DCC_LANES; l++)
            if (fl[l] && id[l] < fail_id) fail_id = id[l];
        for (int l = 0; l < DCC_LANES; l++) {
            if (!live[l]) continue;
            steps[l] += n;
            if (fl[l] || id[l] > fail_id) {   /* failed, or after a failed strand */
                live[l] = 0;
                continue;
            }
            int r = (int)rs[l];
            if (r == DCC_ACTIVE && !(limit != 0 && steps[l] >= limit)) continue;
            dcc_strand_t *s = &S[id[l]];
            dcc_lanes_get(&L, l, s);
            if (r == DCC_STABILIZE) {
                X->self = id[l];
                int was = X->failed;
                X->failed = 0;
                dcc_strand_stabilize(G, s, X);
                if (X->failed && id[l] < fail_id) fail_id = id[l];
                X->failed |= was;
                status[id[l]] = DCC_ST_STABLE;
            } else if (r == DCC_DIE) {
                status[id[l]] = DCC_ST_DEAD;
            }
            if (steps[l] > X->maxsteps) X->maxsteps = steps[l];
            live[l] = 0;
        }
    }
}

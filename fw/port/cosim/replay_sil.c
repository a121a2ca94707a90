/* The SIL register model (fw/runtime/hal_sil.c) replayed against a co-simulation bus
 * trace (BEEARM_COSIM_TRACE of fw-cosim): the differential test of docs/cosim.md.
 *
 *   replay-sil TRACE
 *
 * The trace is the firmware's own access pattern on the Verilated core: its writes are
 * applied to the model in order, each of its reads is read from the model too and
 * compared with what the RTL answered; each tick edge of the run ("S seq cycle counts")
 * is a bk_hal_sil_sense with the RTL's tick number and time (cycle x 20 ns) and the
 * plant's counts, so both sides count ticks and time alike.  Compared: every register the
 * SIL model claims to model (hal_sil.h); QEPn_STATUS on QERR only (the model has no pin
 * levels and no index); not compared: TIMEBASE, WDOG_COUNT and the live/edge-time encoder
 * words, which the model does not keep (and the firmware does not read).
 * Output: one line per mismatch (at most 50), then "replay: reads=N compared=M
 * mismatches=K ticks=T". */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "beearm/gen/protocol_ids.h"
#include "hal.h"
#include "hal_sil.h"

static int compared_mask(uint32_t off, uint32_t *mask)
{
    *mask = 0xffffffffu;
    if (off == BEEARM_TIMEBASE_OFFSET || off == BEEARM_WDOG_COUNT_OFFSET)
        return 0;
    if (off >= BEEARM_QEP_BASE && off < BEEARM_QEP_BASE + BK_SIL_CHANNELS * BEEARM_QEP_STRIDE) {
        uint32_t reg = (off - BEEARM_QEP_BASE) % BEEARM_QEP_STRIDE;
        if (reg == BEEARM_QEP_STATUS(0) - BEEARM_QEP_BASE) {
            /* QERR only: the SIL model has no index (the plant sends none), the RTL's
             * encoders do (docs/cosim.md) */
            *mask = BEEARM_QEP_STATUS_QERR_MASK;
            return 1;
        }
        return reg == BEEARM_QEP_SNAP_COUNT(0) - BEEARM_QEP_BASE ||
               reg == BEEARM_QEP_INDEX_CTRL(0) - BEEARM_QEP_BASE ||
               reg == BEEARM_QEP_FILTER(0) - BEEARM_QEP_BASE;
    }
    return 1;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: replay-sil TRACE\n");
        return 2;
    }
    FILE *f = fopen(argv[1], "r");
    if (!f) {
        perror(argv[1]);
        return 2;
    }
    bk_hal_sil_reset();
    char line[512];
    unsigned long reads = 0, compared = 0, bad = 0, ticks = 0;
    uint32_t seq = 0;
    int first = 1;
    while (fgets(line, sizeof line, f)) {
        unsigned off, val;
        if (line[0] == 'R' && sscanf(line + 1, "%x %x", &off, &val) == 2) {
            reads++;
            uint32_t mask, sil = bk_hal_read(off);
            if (!compared_mask(off, &mask))
                continue;
            compared++;
            if ((sil & mask) != (val & mask)) {
                if (bad < 50)
                    printf("MISMATCH tick=%u off=0x%03x rtl=0x%08x sil=0x%08x mask=0x%08x\n", seq,
                           off, val, sil, mask);
                bad++;
            }
        } else if (line[0] == 'W' && sscanf(line + 1, "%x %x", &off, &val) == 2) {
            bk_hal_write(off, val);
        } else if (line[0] == 'S') {
            unsigned long long cyc;
            int32_t c[BK_SIL_CHANNELS];
            if (sscanf(line + 1, "%u %llu %d %d %d %d %d %d", &seq, &cyc, &c[0], &c[1], &c[2],
                       &c[3], &c[4], &c[5]) != 8)
                continue;
            bk_hal_sil_sense(seq, (uint64_t)cyc * (1000000000u / BEEARM_CLK_HZ), c, 0,
                             first ? (uint8_t)BK_SENSE_FLAG_RESTARTED : (uint8_t)0);
            first = 0;
            ticks++;
        }
    }
    fclose(f);
    printf("replay: reads=%lu compared=%lu mismatches=%lu ticks=%lu\n", reads, compared, bad,
           ticks);
    return 0;
}

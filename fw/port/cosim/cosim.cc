/* Co-simulation bridge: the firmware's MMIO HAL against a Verilator model of the shipped
 * core Verilog (hw/core.py → beearm_core.v) against the MuJoCo plant (docs/cosim.md).
 *
 * fw-cosim is fw-host (fw/port/posix/main_host.c, fw/runtime/hil_link.c, the runtime)
 * linked with this file instead of the SIL register model hal_sil.c, and with
 * fw/runtime/hal_mmio.c compiled with -DBK_MMIO_COSIM, so every bk_hal_read/write is the
 * MMIO HAL's own code and reaches bk_cosim_bus_read/write below as one AXI4-Lite
 * transaction on the model, clock by clock (AW+W then B, or AR then R; the core's
 * ready signals are waited for; each access costs its real handshake cycles).
 *
 * The plant side keeps hal_sil.h's interface (the plant link calls it at each HIL sense
 * and actuation), but here it drives pins:
 *   actuation (after the firmware's tick k): the model's state is saved; PASS 1 runs the
 *     RTL to the next tick edge with the encoder pins held, sampling the drive pins
 *     every clock; their mean bridge level over the whole control period (from tick edge
 *     k to tick edge k+1, per the bridge's output mode) is the Q1.15 duty the plant
 *     applies over [k, k+1).  The state is restored.
 *   sense k+1 (the plant stepped): PASS 2 re-runs the same cycles from the saved state
 *     with encoder A/B/Z generated from the plant's motor-angle counts: the count moves
 *     from count(k) to count(k+1) in evenly spaced single steps (x4 Gray code, index Z
 *     high while count ≡ 0 mod the counts per motor revolution), the last one at least
 *     COSIM_EDGE_MARGIN clocks before the tick edge, so the QEP's snapshot at that edge
 *     is the plant's count.  The drive pins of pass 2 must equal pass 1's (the PWM does
 *     not depend on the encoders): any difference is counted (voltage_mismatch).
 *     At the tick edge the RTL latches the snapshot and raises PENDING; the IRQ line
 *     rises one clock later, and only then does the control tick run: the tick IRQ
 *     drives the control tick.
 * Why two passes: the plant needs the period's voltage before it can say where the
 * motors went, and the encoders need to know where they went while the period runs.
 * The drive pins do not depend on the encoder pins, so pass 1 gives the exact voltage;
 * the model state is 1.5 kB, so a save/restore costs nothing next to the passes.
 *
 * Time is the RTL's: the runtime's clock (bk_osal_now_ns in runtime.c, renamed to
 * bk_cosim_now_ns for this build) is the model's cycle count × 20 ns, so a tick's
 * execution time is what its bus accesses take (the CPU's own instructions are not
 * modelled) and runs are deterministic.
 *
 * Environment (set by beearm.cosim):
 *   BEEARM_COSIM_MOTOR_COUNTS  counts per motor revolution per joint (4 × CPR), comma list
 *   BEEARM_COSIM_BRIDGE        pwm_dir | lap | in1_in2: how the H-bridge reads pins A/B/EN.
 *                              The firmware configures PWM_DIR (armio.c); for lap and
 *                              in1_in2 the bridge puts that mode (and, for lap, the dead
 *                              time) into the MODE/DEADTIME fields of every PWMn_CONFIG
 *                              write on its way to the bus, like a port for such a board
 *                              would: the duty's meaning (±P full scale) is the same in
 *                              every mode (hw/pwm.py)
 *   BEEARM_COSIM_DEADTIME      lap only: dead time in clocks (default 25 = 500 ns)
 *   BEEARM_COSIM_PRESET        1 (default): at the first sense the harness writes each
 *                              QEPn_LOAD with the plant's count (an absolute start, as SIL);
 *                              0: the encoders count from power-up (the homing case)
 *   BEEARM_COSIM_FAULTS        comma list of injected faults, K = plant tick, J = joint:
 *                              nopet@K      from K on the firmware's WDOG_PET writes are lost
 *                              hang@K       from K on no firmware write reaches the bus
 *                                           (a hung CPU: reads have no side effects)
 *                              late@K       tick K's writes land after the next tick edge
 *                              glitch:J@K   one illegal A/B transition on encoder J
 *                              stuck:J@K    encoder J's phase A stuck from K on
 *   BEEARM_COSIM_STATS         write a JSON summary there at exit
 *   BEEARM_COSIM_TRACE         write every bus access there (text, for the SIL-vs-RTL
 *                              differential test, fw/port/cosim/replay_sil.c)
 *   BEEARM_COSIM_PASS1         full: simulate every pass 1 to the tick edge instead of
 *                              completing it by the PWM's periodicity where that is exact
 *   BEEARM_COSIM_EVAL          public: Verilator's eval() twice per clock instead of the
 *                              direct calls of its generated scheduler (see step())
 *   BEEARM_COSIM_IDLE          0: the full posedge block on every clock, not the ones
 *                              specialised for the idle bus (-DCOSIM_IDLE builds);
 *                              2: levels 1 and 2 only, not level 3 (every QEP at rest) */
#include <sys/resource.h>
#include <time.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "Vbeearm_core.h"
#include "Vbeearm_core___024root.h"
#include "verilated.h"

extern "C" {
#include "beearm/gen/protocol_ids.h"
#include "beearm/gen/regmap.h"
#include "hal_sil.h"
uint32_t bk_cosim_bus_read(uintptr_t addr);
void bk_cosim_bus_write(uintptr_t addr, uint32_t value);
uint64_t bk_cosim_now_ns(void);
}

#ifndef COSIM_PUBLIC_EVAL_ONLY
/* Verilator's generated scheduler for this design has exactly one input-combinational
 * block and one posedge block (checked by beearm.cosim when it builds): calling them
 * directly skips the negedge eval and the input block when no input changed. */
void Vbeearm_core___024root___ico_sequent__TOP__0(Vbeearm_core___024root *vlSelf);
void Vbeearm_core___024root___nba_sequent__TOP__0(Vbeearm_core___024root *vlSelf);
#endif
#ifdef COSIM_IDLE
#include <functional>

#include "Vbeearm_core__Syms.h"
namespace
{
#include "cosim_idle.inc"
}
#endif

/* Internal signals of the core inside the model (public_flat_rd in cosim.vlt). */
#ifdef COSIM_RST_TIED
#define CORE_SIG(name) cosim_top__DOT__core__DOT__##name
#define COSIM_MODEL "rst_tied"
#else
#define CORE_SIG(name) beearm_core__DOT__##name
#define COSIM_MODEL "reset_pin"
#endif

namespace
{

constexpr int NJ = BK_SIL_CHANNELS;
constexpr uint64_t NS_PER_CYCLE = 1000000000ull / BEEARM_CLK_HZ;
constexpr uint64_t COSIM_EDGE_MARGIN = 32; /* last encoder edge at least this before the tick */
constexpr uint64_t COSIM_PRESET_GAP = 16; /* clocks between the preset's phase steps */

enum Bridge {
    BR_PWM_DIR = 0,
    BR_LAP = 1,
    BR_IN1_IN2 = 2
};
constexpr uint32_t PAT_NONE = 0xffffffffu; /* no pin sample in the current run */
enum FaultKind {
    F_NOPET,
    F_HANG,
    F_LATE,
    F_GLITCH,
    F_STUCK
};
struct Fault {
    FaultKind kind;
    int joint;
    uint32_t tick;
    bool done;
};

struct Acc { /* one control period's drive-pin samples */
    int64_t level[NJ];
    uint64_t en_cycles[NJ];
    uint64_t cycles;
};

struct Sim {
    VerilatedContext *ctx = nullptr;
    Vbeearm_core *top = nullptr;
    Vbeearm_core___024root *r = nullptr;
    bool fast = true, dirty = true;
    /* -DCOSIM_IDLE: the posedge block specialised for the idle bus (cosim_idle.inc,
     * fw/port/cosim/idle_gen.py; level 2: also the configuration at its reset value; level 3:
     * also every QEP channel at rest) runs while idle_level > 0: the last full block (for
     * level 3: or a level-2 block) left the model in that level's state and no input changed
     * since (an input change runs the input block, which resets the level) */
    bool use_idle = false;
    int idle_level = 0, idle_max = 3; /* level 3: also every QEP channel at rest (idle_gen.py) */
    uint64_t idle_clocks[3] = {};
    uint64_t now = 0; /* posedges since the model was built */
    Bridge bridge = BR_PWM_DIR;
    uint32_t deadtime = 25; /* lap: PWMn_CONFIG.DEADTIME the bridge substitutes */
    uint64_t config_rewrites = 0;
    bool preset = true;
    int64_t motor_counts[NJ];
    /* encoder generator */
    int64_t gen[NJ]; /* absolute count the pins show */
    int64_t from[NJ], to[NJ]; /* pass 2: count(k) -> count(k+1) */
    uint64_t span_t0 = 0, span_len = 0;
    bool moving = false;
    uint64_t enc_due = UINT64_MAX; /* pass 2: S.now of the next encoder step of any joint */
    uint64_t enc_next[NJ]; /* per joint: span time t of its next step */
    /* drive pins, run-length accumulated (sample_pins): the packed pattern of the last
     * sample and how many samples since it began that are not yet in `acc` */
    uint32_t pat = PAT_NONE;
    uint64_t run = 0;
    uint8_t stuck_mask = 0, stuck_a = 0;
    /* periods */
    Acc acc{}, pass1{};
    bool have_pass1 = false;
    uint64_t nominal_period = 50000;
    /* save point */
    alignas(64) unsigned char saved_root[sizeof(Vbeearm_core___024root)];
    Acc saved_acc{};
    uint64_t saved_now = 0;
    int64_t saved_gen[NJ];
    /* session */
    bool started = false;
    uint32_t plant_tick = 0; /* plant tick of the current period */
    uint64_t last_sim_ns = 0;
    std::vector<Fault> faults;
    bool hang = false, nopet = false, late = false;
    std::vector<std::pair<uint32_t, uint32_t>> deferred;
    /* statistics */
    uint64_t evaluated = 0, pass1_cycles = 0, reads = 0, writes = 0, bus_cycles = 0, slverr = 0;
    uint64_t tick_bus_cycles = 0, tick_bus_max = 0, mismatches = 0, swallowed = 0, ticks = 0;
    uint64_t last_pet_cycle = 0, bite_pins_cycle = 0, wdog_timeout = BEEARM_WDOG_TIMEOUT_RESET;
    /* pass 1 by periodicity (see bk_hal_sil_actuation) */
    bool predict = true;
    uint64_t last_edge = 0, period_len = 0, last_arm_cycle = 0, predicted = 0;
    unsigned unsure = 2; /* periods that must be simulated in full (start, TICK writes) */
    uint32_t pwm_period[NJ], pwm_hold = 0;
    uint32_t pwm_deadtime[NJ] = {}; /* PWMn_CONFIG.DEADTIME as last written (LAP's on-delay) */
    bool pwm_period_dirty = false;
    std::vector<uint32_t> ring_pat; /* pass 1: packed drive pins of the last P samples */
    bool drives_were_on = false;
    int64_t qerr_glitch_cycle = -1, overrun_reads = 0;
    double wall_s = 0, cpu_s = 0;
    FILE *trace = nullptr;
    std::string stats_path;
    uint32_t trace_tick = 0;
};

Sim S;

int64_t mod(int64_t a, int64_t n)
{
    return ((a % n) + n) % n;
}

/* x4 Gray code: count 0,1,2,3 -> AB 00, 10, 11, 01 (A leading B counts up). */
void set_encoder_pins()
{
    uint8_t a = 0, b = 0, z = 0;
    for (int j = 0; j < NJ; j++) {
        int64_t p = mod(S.gen[j], 4);
        uint8_t aj = (p == 1 || p == 2), bj = (p == 2 || p == 3);
        if (S.stuck_mask & (1u << j))
            aj = (S.stuck_a >> j) & 1u;
        a |= (uint8_t)(aj << j);
        b |= (uint8_t)(bj << j);
        z |= (uint8_t)((mod(S.gen[j], S.motor_counts[j]) == 0) << j);
    }
    if (S.r->enc_a != a || S.r->enc_b != b || S.r->enc_z != z) {
        S.r->enc_a = a;
        S.r->enc_b = b;
        S.r->enc_z = z;
        S.dirty = true;
    }
}

/* Bridge level of drive j from its pins: +1, -1 or 0 (the plant is a voltage source:
 * brake, coast and dead-time freewheeling are all 0 V here, docs/cosim.md). */
inline int level(unsigned a, unsigned b, unsigned en)
{
    if (!en)
        return 0;
    if (S.bridge == BR_PWM_DIR)
        return a ? (b ? -1 : 1) : 0;
    return (a && !b) ? 1 : (!a && b) ? -1 : 0;
}

/* The drive pins are sampled after every posedge, but they change a few times per PWM
 * period: sample_pins() compares the packed pins with the last sample's and only counts
 * the run; the run is added to `acc` (its pattern's level × its length) when the pins
 * change or `acc` is needed (flush_pins).  Exactly the per-sample sums. */
inline uint32_t pins_now()
{
    return (uint32_t)S.r->drv_a | (uint32_t)S.r->drv_b << 8 | (uint32_t)S.r->drv_en << 16;
}

void flush_pins()
{
    if (S.run && S.pat != PAT_NONE) {
        unsigned a = S.pat & 0xffu, b = (S.pat >> 8) & 0xffu, en = S.pat >> 16;
        int64_t n = (int64_t)S.run;
        for (int j = 0; j < NJ; j++) {
            if (!((en >> j) & 1u))
                continue;
            S.acc.level[j] += n * level((a >> j) & 1u, (b >> j) & 1u, 1);
            S.acc.en_cycles[j] += (uint64_t)n;
        }
        S.acc.cycles += S.run;
    }
    S.run = 0;
}

/* `acc` restarted or restored: the next sample starts a new run. */
void reset_pins()
{
    S.run = 0;
    S.pat = PAT_NONE;
}

void pins_changed(uint32_t p)
{
    flush_pins();
    S.pat = p;
    if (p >> 16) {
        S.drives_were_on = true;
    } else if (S.drives_were_on) {
        S.drives_were_on = false;
        S.bite_pins_cycle = S.now; /* last time every enable fell */
    }
}

inline void sample_pins()
{
    uint32_t p = pins_now();
    if (p != S.pat)
        pins_changed(p);
    S.run++;
}

void settle()
{
    if (S.fast) {
#ifndef COSIM_PUBLIC_EVAL_ONLY
        if (S.dirty) {
            Vbeearm_core___024root___ico_sequent__TOP__0(S.r);
            S.idle_level = 0;
        }
#endif
    } else {
        S.top->clk = 0;
        S.top->eval();
    }
    S.dirty = false;
}

/* One clock: inputs as set, settle, posedge.  Returns whether it was a tick edge. */
inline bool step()
{
    settle();
    bool tick = S.r->CORE_SIG(tick_status_pending_set);
    if (S.fast) {
#ifndef COSIM_PUBLIC_EVAL_ONLY
        S.r->clk = 1;
#ifdef COSIM_IDLE
        if (S.idle_level) {
            bool bad;
#ifdef COSIM_QEP_REST
            if (S.idle_level == 3)
                bad = cosim_nba_qep_rest(S.r);
            else
#endif
                bad = S.idle_level == 2 ? cosim_nba_rest(S.r) : cosim_nba_idle(S.r);
            if (bad) {
                std::fprintf(
                    stderr,
                    "fw-cosim: idle-bus block (level %d) left its assumption at cycle %llu\n",
                    S.idle_level, (unsigned long long)S.now);
                std::abort();
            }
            S.idle_clocks[S.idle_level - 1]++;
#ifdef COSIM_QEP_REST
            /* the level-2 block keeps level 2's state: the QEP channels settle into level 3
             * a few clocks after an encoder pin changed, without an input change */
            if (S.idle_level == 2 && S.idle_max >= 3 && cosim_qep_rest_state(S.r))
                S.idle_level = 3;
#endif
        } else {
            Vbeearm_core___024root___nba_sequent__TOP__0(S.r);
            S.idle_level = !S.use_idle             ? 0
                           : cosim_rest_state(S.r) ? 2
                           : cosim_idle_state(S.r) ? 1
                                                   : 0;
#ifdef COSIM_QEP_REST
            if (S.idle_level == 2 && S.idle_max >= 3 && cosim_qep_rest_state(S.r))
                S.idle_level = 3;
#endif
        }
#else
        Vbeearm_core___024root___nba_sequent__TOP__0(S.r);
#endif
        S.r->clk = 0;
#endif
    } else {
        S.top->clk = 1;
        S.top->eval();
    }
    S.now++;
    S.evaluated++;
    return tick;
}

/* Encoder generator during pass 2: joint j has made done(t) of its n = |count(k+1) −
 * count(k)| steps by cycle t of the span (length len):
 *     done(t) = n for t ≥ len, else min(n, floor((2tn + len) / 2len)),
 * i.e. step i (0..n-1) at t = ceil((2i+1)·len / 2n), evenly spaced.  done(t) only changes
 * at those times, so the generator is evaluated there only (enc_due), not every clock. */
uint64_t enc_done(uint64_t t, uint64_t n)
{
    uint64_t done = t >= S.span_len ? n : (2 * t * n + S.span_len) / (2 * S.span_len);
    return done > n ? n : done;
}

/* The first span time after t at which done() exceeds `done` (UINT64_MAX: never). */
uint64_t enc_next_change(uint64_t t, uint64_t done, uint64_t n)
{
    if (done >= n)
        return UINT64_MAX;
    uint64_t c =
        ((2 * done + 1) * S.span_len + 2 * n - 1) / (2 * n); /* ceil((2·done+1)·len / 2n) */
    if (c > S.span_len)
        c = S.span_len;
    return c > t ? c : t + 1;
}

void advance_encoders()
{
    if (!S.moving || S.now < S.enc_due)
        return;
    uint64_t t = S.now - S.span_t0, due = UINT64_MAX;
    bool any = false;
    for (int j = 0; j < NJ; j++) {
        int64_t d = S.to[j] - S.from[j];
        if (d == 0)
            continue;
        uint64_t n = (uint64_t)(d < 0 ? -d : d);
        if (S.enc_next[j] <= t) {
            uint64_t done = enc_done(t, n);
            int64_t g = S.from[j] + (d < 0 ? -(int64_t)done : (int64_t)done);
            if (g != S.gen[j]) {
                S.gen[j] = g;
                any = true;
            }
            S.enc_next[j] = enc_next_change(t, done, n);
        }
        if (S.enc_next[j] < due)
            due = S.enc_next[j];
    }
    S.enc_due = due == UINT64_MAX ? UINT64_MAX : S.span_t0 + due;
    if (any)
        set_encoder_pins();
}

/* Start of a pass-2 span: every joint's generator is due at once. */
void start_encoders()
{
    for (int j = 0; j < NJ; j++)
        S.enc_next[j] = 0;
    S.enc_due = S.span_t0;
    S.moving = true;
}

/* Clock until the next tick edge (inclusive); pins sampled after every posedge except
 * the tick edge's, which belongs to the next period.  `limit`: give up after that many
 * clocks (tick timer off); returns whether a tick edge was reached. */
bool run_to_tick(bool encoders, uint64_t limit)
{
    for (uint64_t i = 0; i < limit; i++) {
        if (encoders)
            advance_encoders();
        if (step())
            return true;
        sample_pins();
    }
    return false;
}

void save()
{
    flush_pins();
    std::memcpy(S.saved_root, (void *)S.r, sizeof S.saved_root);
    S.saved_acc = S.acc;
    S.saved_now = S.now;
    std::memcpy(S.saved_gen, S.gen, sizeof S.gen);
}

void restore()
{
    std::memcpy((void *)S.r, S.saved_root, sizeof S.saved_root);
    S.acc = S.saved_acc;
    reset_pins();
    S.now = S.saved_now;
    std::memcpy(S.gen, S.saved_gen, sizeof S.gen);
    S.dirty = true;
}

/* ---- the AXI4-Lite master ----------------------------------------------------------- */

void idle_bus()
{
    S.r->s_axi_awvalid = 0;
    S.r->s_axi_wvalid = 0;
    S.r->s_axi_arvalid = 0;
    S.r->s_axi_bready = 1;
    S.r->s_axi_rready = 1;
    S.dirty = true;
}

/* One clock of a transaction: settle with the current valids, see which handshakes
 * the posedge will make, clock. */
struct Hs {
    bool aw, w, b, ar, r;
};
Hs bus_clock()
{
    settle();
    Hs h{S.r->s_axi_awvalid && S.r->s_axi_awready, S.r->s_axi_wvalid && S.r->s_axi_wready,
         S.r->s_axi_bvalid && S.r->s_axi_bready, S.r->s_axi_arvalid && S.r->s_axi_arready,
         S.r->s_axi_rvalid && S.r->s_axi_rready};
    uint32_t rdata = S.r->s_axi_rdata;
    (void)rdata;
    step();
    sample_pins();
    S.bus_cycles++;
    S.tick_bus_cycles++;
    return h;
}

uint32_t axi_read(uint32_t off)
{
    S.r->s_axi_araddr = off & 0xfffu;
    S.r->s_axi_arvalid = 1;
    S.r->s_axi_arprot = 0;
    S.dirty = true;
    uint32_t v = 0;
    for (int guard = 0; guard < 1000; guard++) {
        settle();
        bool r_hs = S.r->s_axi_rvalid && S.r->s_axi_rready;
        v = S.r->s_axi_rdata;
        unsigned resp = S.r->s_axi_rresp;
        Hs h = bus_clock();
        if (h.ar) {
            S.r->s_axi_arvalid = 0;
            S.dirty = true;
        }
        if (r_hs) {
            if (resp)
                S.slverr++;
            return v;
        }
    }
    std::fprintf(stderr, "fw-cosim: AXI read 0x%03x never answered\n", off);
    std::exit(4);
}

void axi_write(uint32_t off, uint32_t v)
{
    S.r->s_axi_awaddr = off & 0xfffu;
    S.r->s_axi_awprot = 0;
    S.r->s_axi_awvalid = 1;
    S.r->s_axi_wdata = v;
    S.r->s_axi_wstrb = 0xf;
    S.r->s_axi_wvalid = 1;
    S.dirty = true;
    for (int guard = 0; guard < 1000; guard++) {
        settle();
        bool b_hs = S.r->s_axi_bvalid && S.r->s_axi_bready;
        unsigned resp = S.r->s_axi_bresp;
        Hs h = bus_clock();
        if (h.aw)
            S.r->s_axi_awvalid = 0;
        if (h.w)
            S.r->s_axi_wvalid = 0;
        if (h.aw || h.w)
            S.dirty = true;
        if (b_hs) {
            if (resp)
                S.slverr++;
            return;
        }
    }
    std::fprintf(stderr, "fw-cosim: AXI write 0x%03x never answered\n", off);
    std::exit(4);
}

/* ---- set-up, statistics ----------------------------------------------------------------- */

void parse_faults(const char *s)
{
    std::string all = s ? s : "";
    size_t pos = 0;
    while (pos < all.size()) {
        size_t e = all.find(',', pos);
        std::string f = all.substr(pos, e == std::string::npos ? std::string::npos : e - pos);
        pos = e == std::string::npos ? all.size() : e + 1;
        if (f.empty())
            continue;
        Fault x{F_NOPET, -1, 0, false};
        size_t at = f.find('@');
        if (at == std::string::npos)
            goto bad;
        x.tick = (uint32_t)std::strtoul(f.c_str() + at + 1, nullptr, 10);
        {
            std::string name = f.substr(0, at);
            size_t colon = name.find(':');
            if (colon != std::string::npos) {
                x.joint = std::atoi(name.c_str() + colon + 1);
                name = name.substr(0, colon);
                if (x.joint < 0 || x.joint >= NJ)
                    goto bad;
            }
            if (name == "nopet")
                x.kind = F_NOPET;
            else if (name == "hang")
                x.kind = F_HANG;
            else if (name == "late")
                x.kind = F_LATE;
            else if (name == "glitch" && x.joint >= 0)
                x.kind = F_GLITCH;
            else if (name == "stuck" && x.joint >= 0)
                x.kind = F_STUCK;
            else
                goto bad;
        }
        S.faults.push_back(x);
        continue;
    bad:
        std::fprintf(stderr, "fw-cosim: bad BEEARM_COSIM_FAULTS entry '%s'\n", f.c_str());
        std::exit(2);
    }
}

double process_cpu_s()
{
    rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

void write_stats()
{
    if (S.stats_path.empty())
        return;
    FILE *f = std::fopen(S.stats_path.c_str(), "w");
    if (!f)
        return;
    std::fprintf(
        f,
        "{\"backend\": \"cosim\", \"model\": \"%s\", \"eval\": \"%s\", \"bridge\": %d, \"preset\": "
        "%d,\n"
        " \"cycles\": %llu, \"cycles_evaluated\": %llu, \"pass1_cycles\": %llu, \"ticks\": %llu,\n"
        " \"rtl_wall_s\": %.6f, \"reads\": %llu, \"writes\": %llu, \"bus_cycles\": %llu,\n"
        " \"tick_bus_cycles_max\": %llu, \"slverr\": %llu, \"voltage_mismatch\": %llu,\n"
        " \"swallowed_writes\": %llu, \"last_pet_cycle\": %llu, \"drives_off_cycle\": %llu,\n"
        " \"wdog_timeout\": %llu, \"glitch_cycle\": %lld, \"overrun_reads\": %lld,\n"
        " \"pass1\": \"%s\", \"pass1_predicted\": %llu, \"deadtime\": %u, \"config_rewrites\": "
        "%llu,\n"
        " \"idle_block\": %d, \"idle_clocks\": %llu, \"rest_clocks\": %llu, \"qep_rest_clocks\": "
        "%llu,\n"
        " \"rtl_cpu_s\": %.6f, \"process_cpu_s\": %.6f}\n",
        COSIM_MODEL, S.fast ? "direct" : "public", (int)S.bridge, (int)S.preset,
        (unsigned long long)S.now, (unsigned long long)S.evaluated,
        (unsigned long long)S.pass1_cycles, (unsigned long long)S.ticks, S.wall_s,
        (unsigned long long)S.reads, (unsigned long long)S.writes, (unsigned long long)S.bus_cycles,
        (unsigned long long)S.tick_bus_max, (unsigned long long)S.slverr,
        (unsigned long long)S.mismatches, (unsigned long long)S.swallowed,
        (unsigned long long)S.last_pet_cycle, (unsigned long long)S.bite_pins_cycle,
        (unsigned long long)S.wdog_timeout, (long long)S.qerr_glitch_cycle,
        (long long)S.overrun_reads, S.predict ? "periodic" : "full",
        (unsigned long long)S.predicted, S.bridge == BR_LAP ? S.deadtime : 0u,
        (unsigned long long)S.config_rewrites, (int)S.use_idle,
        (unsigned long long)(S.idle_clocks[0] + S.idle_clocks[1] + S.idle_clocks[2]),
        (unsigned long long)(S.idle_clocks[1] + S.idle_clocks[2]),
        (unsigned long long)S.idle_clocks[2], S.cpu_s, process_cpu_s());
    std::fclose(f);
}

double
cpu_now() /* this thread's CPU time: what the RTL costs on a machine shared with other jobs */
{
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

struct Clock {
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    double c0 = cpu_now();
    ~Clock()
    {
        S.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        S.cpu_s += cpu_now() - c0;
    }
};

void build_model()
{
    S.ctx = new VerilatedContext;
    S.top = new Vbeearm_core{S.ctx};
    S.r = S.top->rootp;
    const char *ev = std::getenv("BEEARM_COSIM_EVAL");
#ifdef COSIM_PUBLIC_EVAL_ONLY
    S.fast = false;
#else
    S.fast = !(ev && !std::strcmp(ev, "public"));
#endif
#ifdef COSIM_IDLE
    const char *idle = std::getenv("BEEARM_COSIM_IDLE");
    S.use_idle = S.fast && !(idle && !std::strcmp(idle, "0"));
    S.idle_max = idle && !std::strcmp(idle, "2") ? 2 : 3;
#endif
    const char *br = std::getenv("BEEARM_COSIM_BRIDGE");
    S.bridge = !br || !std::strcmp(br, "pwm_dir") ? BR_PWM_DIR
               : !std::strcmp(br, "lap")          ? BR_LAP
               : !std::strcmp(br, "in1_in2")
                   ? BR_IN1_IN2
                   : (std::fprintf(stderr, "fw-cosim: bad bridge\n"), std::exit(2), BR_PWM_DIR);
    if (const char *dt = std::getenv("BEEARM_COSIM_DEADTIME"))
        S.deadtime = (uint32_t)std::strtoul(dt, nullptr, 10) & 0xffu;
    const char *pre = std::getenv("BEEARM_COSIM_PRESET");
    S.preset = !(pre && !std::strcmp(pre, "0"));
    const char *mc = std::getenv("BEEARM_COSIM_MOTOR_COUNTS");
    for (int j = 0; j < NJ; j++)
        S.motor_counts[j] = 2000;
    if (mc) {
        const char *p = mc;
        for (int j = 0; j < NJ && *p; j++) {
            char *e;
            long v = std::strtol(p, &e, 10);
            if (v > 0)
                S.motor_counts[j] = v;
            p = *e == ',' ? e + 1 : e;
        }
    } else {
        std::fprintf(
            stderr,
            "fw-cosim: BEEARM_COSIM_MOTOR_COUNTS not set, 2000 counts per motor revolution\n");
    }
    parse_faults(std::getenv("BEEARM_COSIM_FAULTS"));
    const char *p1 = std::getenv("BEEARM_COSIM_PASS1");
    S.predict = !(p1 && !std::strcmp(p1, "full"));
    for (int j = 0; j < NJ; j++)
        S.pwm_period[j] = BEEARM_PWM_PERIOD_RESET;
    if (const char *sp = std::getenv("BEEARM_COSIM_STATS"))
        S.stats_path = sp;
    if (const char *tp = std::getenv("BEEARM_COSIM_TRACE"))
        S.trace = std::fopen(tp, "w");
    std::atexit(write_stats);

    /* power-up: every input low, encoders at count 0 (public eval, which also runs
     * Verilator's initial/settle code: every register takes its declared initial value) */
    std::memset(S.gen, 0, sizeof S.gen);
    S.top->clk = 0;
#ifdef COSIM_RST_TIED
    /* reset tied low (cosim_top): the initial values are the reset values (Amaranth's
     * init), so this is the state the reset below leaves (beearm.rig.cosim.tied_ok;
     * tests/rig/test_cosim.py compares the two models' runs) */
    idle_bus();
    set_encoder_pins();
    S.top->eval();
#else
    /* the reference model: reset through the core's pin for 4 clocks */
    S.top->rst = 1;
    idle_bus();
    set_encoder_pins();
    S.top->eval();
    for (int i = 0; i < 4; i++) {
        S.top->clk = 1;
        S.top->eval();
        S.top->clk = 0;
        S.top->eval();
    }
    S.top->rst = 0;
    S.top->eval();
#endif
    S.dirty = true;
    std::fprintf(stderr, "fw-cosim: Verilated beearm_core (%s), %s eval, bridge %s\n", COSIM_MODEL,
                 S.fast ? "direct" : "public",
                 S.bridge == BR_PWM_DIR ? "pwm_dir"
                 : S.bridge == BR_LAP   ? "lap"
                                        : "in1_in2");
}

void fault_tick(uint32_t k)
{
    for (auto &f : S.faults) {
        if (f.done || k < f.tick || f.kind == F_GLITCH)
            continue; /* glitches: in pass 2 */
        f.done = true;
        switch (f.kind) {
            case F_NOPET: S.nopet = true; break;
            case F_HANG: S.hang = true; break;
            case F_LATE: S.late = true; break;
            case F_STUCK:
                S.stuck_a =
                    (uint8_t)((S.stuck_a & ~(1u << f.joint)) | (S.r->enc_a & (1u << f.joint)));
                S.stuck_mask |= (uint8_t)(1u << f.joint);
                break;
            case F_GLITCH: break;
        }
    }
}

} // namespace

/* ---- the firmware's side ------------------------------------------------------------ */

extern "C" uint64_t bk_cosim_now_ns(void)
{
    return S.now * NS_PER_CYCLE;
}

extern "C" uint32_t bk_cosim_bus_read(uintptr_t addr)
{
    Clock c;
    uint32_t off = (uint32_t)(addr - (uintptr_t)BEEARM_REG_BASE);
    uint32_t v = axi_read(off);
    S.reads++;
    if (off == BEEARM_TICK_STATUS_OFFSET && (v & BEEARM_TICK_STATUS_OVERRUN_MASK))
        S.overrun_reads++;
    if (S.trace)
        std::fprintf(S.trace, "R %x %x\n", off, v);
    return v;
}

extern "C" void bk_cosim_bus_write(uintptr_t addr, uint32_t v)
{
    Clock c;
    uint32_t off = (uint32_t)(addr - (uintptr_t)BEEARM_REG_BASE);
    if (S.bridge != BR_PWM_DIR)
        for (int j = 0; j < NJ; j++)
            if (off == BEEARM_PWM_CONFIG(j)) { /* the board's bridge type: mode (+ dead time) */
                uint32_t mode = S.bridge == BR_LAP ? BEEARM_PWM_CONFIG_MODE_LAP
                                                   : BEEARM_PWM_CONFIG_MODE_IN1_IN2;
                uint32_t dt = S.bridge == BR_LAP ? S.deadtime : 0u;
                v = (v & ~(BEEARM_PWM_CONFIG_MODE_MASK | BEEARM_PWM_CONFIG_DEADTIME_MASK)) |
                    (mode << BEEARM_PWM_CONFIG_MODE_SHIFT) |
                    (dt << BEEARM_PWM_CONFIG_DEADTIME_SHIFT);
                S.config_rewrites++;
            }
    if (S.trace)
        std::fprintf(S.trace, "W %x %x\n", off, v);
    if (S.hang || (S.nopet && off == BEEARM_WDOG_PET_OFFSET)) {
        S.swallowed++;
        return;
    }
    if (S.late) {
        S.deferred.emplace_back(off, v);
        return;
    }
    axi_write(off, v);
    S.writes++;
    if (off == BEEARM_WDOG_PET_OFFSET && v == BEEARM_WDOG_PET_MAGIC)
        S.last_pet_cycle = S.now;
    if (off == BEEARM_WDOG_TIMEOUT_OFFSET)
        S.wdog_timeout = v;
    if (off == BEEARM_CONTROL_OFFSET)
        S.last_arm_cycle = S.now;
    if (off == BEEARM_TICK_PERIOD_OFFSET || off == BEEARM_TICK_CONTROL_OFFSET)
        S.unsure = 2;
    if (off == BEEARM_PWM_HOLD_OFFSET)
        S.pwm_hold = v;
    for (int j = 0; j < NJ; j++)
        if (off == BEEARM_PWM_CONFIG(j))
            S.pwm_deadtime[j] =
                (v & BEEARM_PWM_CONFIG_DEADTIME_MASK) >> BEEARM_PWM_CONFIG_DEADTIME_SHIFT;
    for (int j = 0; j < NJ; j++)
        if (off == BEEARM_PWM_PERIOD(j) && v != S.pwm_period[j]) {
            S.pwm_period[j] = v & BEEARM_PWM_PERIOD_VALUE_MASK;
            S.pwm_period_dirty = true;
        }
}

/* ---- the plant's side (hal_sil.h) --------------------------------------------------- */

extern "C" void bk_hal_sil_reset(void)
{
    if (!S.top)
        build_model();
}

extern "C" int bk_hal_sil_sense(uint32_t tick, uint64_t sim_time_ns,
                                const int32_t counts[BK_SIL_CHANNELS], uint8_t qerr_mask,
                                uint8_t flags)
{
    (void)qerr_mask; /* the RTL decodes its own quadrature errors from the pins */
    Clock c;
    if (!S.top)
        build_model();
    if (S.started && sim_time_ns > S.last_sim_ns) {
        uint64_t p = (sim_time_ns - S.last_sim_ns) / NS_PER_CYCLE;
        if (p)
            S.nominal_period = p;
    }
    S.last_sim_ns = sim_time_ns;
    if (!S.started || (flags & BK_SENSE_FLAG_RESTARTED)) {
        /* Session start: walk each encoder's pins to the plant's quadrature phase (one
         * legal step at a time), then (preset) load the plant's absolute count. */
        S.started = true;
        for (int step_i = 0; step_i < 2; step_i++) {
            bool any = false;
            for (int j = 0; j < NJ; j++) {
                int64_t d = mod((int64_t)counts[j] - S.gen[j], 4);
                if (d == 0)
                    continue;
                S.gen[j] += d == 3 ? -1 : 1;
                any = true;
            }
            if (!any)
                break;
            set_encoder_pins();
            for (uint64_t i = 0; i < COSIM_PRESET_GAP; i++) {
                step();
                sample_pins();
            }
        }
        for (int j = 0; j < NJ; j++)
            S.gen[j] = counts[j]; /* same phase: only Z may change */
        set_encoder_pins();
        for (uint64_t i = 0; i < COSIM_PRESET_GAP; i++) {
            step();
            sample_pins();
        }
        if (S.preset)
            for (int j = 0; j < NJ; j++)
                axi_write(BEEARM_QEP_LOAD(j), (uint32_t)counts[j]);
        if (S.trace)
            std::fprintf(S.trace, "P\n");
        S.moving = false;
        S.have_pass1 = false;
        run_to_tick(false, 4 * S.nominal_period + (1u << 20));
    } else {
        /* PASS 2 of the period that ends now: from the save point, encoders moving. */
        if (S.have_pass1)
            restore();
        fault_tick(S.plant_tick);
        for (int j = 0; j < NJ; j++) {
            S.from[j] = S.gen[j];
            S.to[j] = counts[j];
        }
        uint64_t left = S.have_pass1 ? S.pass1.cycles - (S.acc.cycles) : S.nominal_period;
        S.span_t0 = S.now;
        S.span_len = left > COSIM_EDGE_MARGIN + 1 ? left - COSIM_EDGE_MARGIN : 1;
        start_encoders();
        uint64_t glitch_at = UINT64_MAX;
        int glitch_j = -1;
        for (auto &f : S.faults)
            if (f.kind == F_GLITCH && !f.done && S.plant_tick >= f.tick) {
                f.done = true;
                glitch_j = f.joint;
                glitch_at = S.now + left / 2;
            }
        bool ticked = false;
        for (uint64_t i = 0; i < 4 * S.nominal_period + (1u << 20); i++) {
            advance_encoders();
            if (S.now == glitch_at) { /* both phases toggle in one clock: illegal */
                S.r->enc_a ^= (uint8_t)(1u << glitch_j);
                S.r->enc_b ^= (uint8_t)(1u << glitch_j);
                S.dirty = true;
                S.qerr_glitch_cycle = (int64_t)S.now;
                /* the generator carries on from the glitched phase: two counts away */
                S.gen[glitch_j] += 2;
                S.from[glitch_j] += 2;
                S.to[glitch_j] += 2;
            }
            if (step()) {
                ticked = true;
                break;
            }
            sample_pins();
        }
        S.moving = false;
        flush_pins();
        if (S.have_pass1) {
            bool same = S.acc.cycles == S.pass1.cycles;
            for (int j = 0; j < NJ && same; j++)
                same = S.acc.level[j] == S.pass1.level[j] &&
                       S.acc.en_cycles[j] == S.pass1.en_cycles[j];
            if (!same)
                S.mismatches++;
        }
        (void)ticked;
        for (int j = 0; j < NJ; j++)
            S.gen[j] = S.to[j];
        S.have_pass1 = false;
    }
    /* Tick edge done: a new period starts.  Its pins from the clock after the edge. */
    S.period_len = S.last_edge ? S.now - S.last_edge : 0;
    S.last_edge = S.now;
    if (S.unsure)
        S.unsure--;
    S.pwm_period_dirty = false;
    S.plant_tick = tick;
    S.acc = Acc{};
    reset_pins();
    sample_pins();
    /* The IRQ (registered) rises one clock after the edge: the control tick starts then. */
    for (int i = 0; i < 4 && !S.r->irq; i++) {
        step();
        sample_pins();
    }
    if (S.late) { /* the previous tick's late writes land now, after this edge */
        S.late = false;
        for (auto &w : S.deferred) {
            axi_write(w.first, w.second);
            S.writes++;
        }
        S.deferred.clear();
    }
    fault_tick(tick);
    S.tick_bus_max = S.tick_bus_cycles > S.tick_bus_max ? S.tick_bus_cycles : S.tick_bus_max;
    S.tick_bus_cycles = 0;
    S.ticks++;
    if (S.trace) {
        std::fprintf(S.trace, "S %llu %llu", (unsigned long long)S.ticks,
                     (unsigned long long)S.now);
        for (int j = 0; j < NJ; j++)
            std::fprintf(S.trace, " %d", counts[j]);
        std::fprintf(S.trace, "\n");
    }
    return 1;
}

extern "C" void bk_hal_sil_actuation(int16_t duty_q15[BK_SIL_CHANNELS], uint8_t *enable_mask)
{
    Clock c;
    if (!S.top)
        build_model();
    /* PASS 1: the rest of this control period with the encoders held, from a save point.
     * By periodicity where that is exact: with no bus write until the tick edge, every
     * PWM channel has sampled its registers within one of its periods P (+2 clocks to
     * the pins, + the dead time in LAP) and repeats from then on, so after W = 2P + 8 +
     * dead time simulated clocks the rest of the period is the last P clocks repeated.  Not used (the whole pass simulated)
     * when the tick edge is not known from the previous period (start, a TICK_* write),
     * a PWM period was written in this period or the channels' periods differ, PWM_HOLD
     * is set, or the watchdog could bite before the edge (last pet or arming + timeout);
     * pass 2 checks every period against it either way (voltage_mismatch). */
    save();
    uint64_t before = S.now;
    uint32_t P = S.pwm_period[0];
    bool same = true;
    for (int j = 1; j < NJ; j++)
        same = same && S.pwm_period[j] == P;
    uint64_t edge = S.last_edge + S.period_len; /* the tick posedge's S.now */
    /* the pins at clock c depend on the raw pulse over [c − dead time, c] (LAP's on-delay
     * counters carry over the boundary): periodic from boundary + 2 + dead time on */
    uint32_t dt_max = 0;
    for (int j = 0; j < NJ; j++)
        dt_max = S.pwm_deadtime[j] > dt_max ? S.pwm_deadtime[j] : dt_max;
    uint64_t W = 2ull * P + 8 + dt_max;
    uint64_t ref = S.last_pet_cycle > S.last_arm_cycle ? S.last_pet_cycle : S.last_arm_cycle;
    bool ok = S.predict && !S.unsure && S.period_len && same && P >= 2 && !S.pwm_period_dirty &&
              !S.pwm_hold && edge > S.now + W + 1 &&
              /* no bite before the edge: not due yet, or already past (bitten or not armed:
               * either way nothing but a bus write changes that) */
              (edge + 16 < ref + S.wdog_timeout || S.now > ref + S.wdog_timeout + 4);
    if (ok) {
        S.ring_pat.assign(P, 0);
        for (uint64_t i = 0; i < W && ok; i++) {
            if (step())
                ok = false; /* the edge came early: fall back below */
            sample_pins();
            if (i >= W - P)
                S.ring_pat[i - (W - P)] = S.pat;
        }
        if (ok) {
            uint64_t n = edge - 1 - S.now; /* samples still to come before the edge */
            uint64_t full = n / P, rem = n % P;
            flush_pins();
            int64_t sl[NJ] = {}, se[NJ] = {}, pl[NJ] = {}, pe[NJ] = {};
            for (uint64_t i = 0; i < P;) { /* the last P samples, run by run */
                uint32_t p = S.ring_pat[i];
                uint64_t e = i + 1;
                while (e < P && S.ring_pat[e] == p)
                    e++;
                uint64_t in_rem = e <= rem ? e - i : i < rem ? rem - i : 0;
                unsigned a = p & 0xffu, b = (p >> 8) & 0xffu, en = p >> 16;
                for (int j = 0; j < NJ; j++) {
                    if (!((en >> j) & 1u))
                        continue;
                    int lv = level((a >> j) & 1u, (b >> j) & 1u, 1);
                    sl[j] += lv * (int64_t)(e - i);
                    se[j] += (int64_t)(e - i);
                    pl[j] += lv * (int64_t)in_rem;
                    pe[j] += (int64_t)in_rem;
                }
                i = e;
            }
            for (int j = 0; j < NJ; j++) {
                S.acc.level[j] += (int64_t)full * sl[j] + pl[j];
                S.acc.en_cycles[j] += (uint64_t)((int64_t)full * se[j] + pe[j]);
            }
            S.acc.cycles += n;
            S.predicted++;
        } else {
            restore();
            save();
        }
    }
    if (!ok)
        run_to_tick(false, 4 * S.nominal_period + (1u << 20));
    S.pass1_cycles += S.now - before;
    flush_pins();
    S.pass1 = S.acc;
    S.have_pass1 = true;
    restore();
    uint8_t en = 0;
    for (int j = 0; j < NJ; j++) {
        int64_t q = S.pass1.cycles ? (S.pass1.level[j] * 32767) / (int64_t)S.pass1.cycles : 0;
        if (q > 32767)
            q = 32767;
        if (q < -32767)
            q = -32767;
        duty_q15[j] = (int16_t)q;
        if (S.pass1.en_cycles[j])
            en = (uint8_t)(en | (1u << j));
    }
    *enable_mask = en;
}

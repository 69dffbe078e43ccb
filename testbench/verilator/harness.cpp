// The C++ harness around the Verilated whole system (`harness_top`: the exported `top`
// plus a wrapper with back-door DPI functions, written by testbench/src/verilator_engine.rs).
// It models the external memory on the system's three ports exactly as the rust-hdl system
// harness (hdl/src/system_harness.rs) does, and answers a small command protocol on
// stdin/stdout so the Rust engine can load chunks, restart the TinyRISC, run and read back.
//
// One cycle (docs/architecture.md §4.6):
//   1. the DMA's port and the pc are registered: serve the fetch at pc and the DMA's read
//      from the memory as at the start of the cycle; clock low, eval;
//   2. if a lw issues, serve its word and eval again;
//   3. the program's faults, in the model's order; the cycle's counters;
//   4. clock high, eval; then the sw and the DMA's write (the DMA's wins).
//
// Commands (one text line each; N words of binary data follow `mem` and `write`, and
// `peek` / `dump` answer with N binary words, little-endian u32):
//   mem N | write BASE N | restart ENTRY | run UNTIL | state | peek RAM START N |
//   dump START N | trace PATH | quit
// Every text answer is one line.
#include "Vharness.h"
#include "Vharness___024root.h"
#include "Vharness__Dpi.h"
#include "svdpi.h"
#include "verilated.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace {

struct Counters {
    uint64_t instructions = 0, loads = 0, stores = 0, morpho = 0, taken = 0;
    uint64_t stalls[16] = {};
};

struct Fault {
    const char* what = nullptr;  // fetch, lw, sw, dma-read, dma-write, illegal
    uint64_t cycle = 0;
    uint32_t pc = 0, addr = 0, word = 0;
};

struct Harness {
    std::unique_ptr<VerilatedContext> ctx;
    std::unique_ptr<Vharness> top;
    std::vector<uint32_t> mem;
    uint64_t cycle = 0;
    uint32_t dma_pc = 0;
    Counters c;
    FILE* trace = nullptr;

    uint32_t op(uint32_t w) const { return (w >> 25) & 63; }
    bool is_branch(uint32_t w) const { return !(w >> 31) && op(w) >= 15 && op(w) <= 18; }
    bool is_dma_op(uint32_t w) const { return (w >> 31) && ((w >> 26) & 31) <= 2; }

    // Clock low: the inputs' consequences. The exported system has no combinational loop
    // between its blocks (no UNOPTFLAT), so one eval settles it.
    void eval_low() { top->eval(); }

    void restart(uint32_t entry) {
        top->clock = 0;
        eval_low();
        svSetScope(svGetScopeFromName("TOP.harness_top"));
        h_restart(entry);
        eval_low();
        h_release();
        eval_low();
        c = Counters();
    }

    void record() {
        if (!trace) return;
        std::fprintf(trace,
                     "%llu in %08x %08x %08x out %08x %08x %x %x %08x %08x %x %x %08x %x %x\n",
                     (unsigned long long)cycle, top->imem_rdata, top->dmem_rdata,
                     top->mem_rdata, top->imem_addr, top->dmem_addr, top->dmem_re,
                     top->dmem_we, top->dmem_wdata, top->mem_addr, top->mem_re, top->mem_we,
                     top->mem_wdata, top->halted, top->trap);
    }

    bool fault(Fault& f, const char* what, uint32_t pc, uint32_t addr, uint32_t word) {
        f.what = what;
        f.cycle = cycle;
        f.pc = pc;
        f.addr = addr;
        f.word = word;
        return false;
    }

    // One cycle; false with `f` set on a program fault (the cycle's edge not taken).
    bool step(Fault& f) {
        const size_t n = mem.size();
        // 1. Registered ports: the DMA's access and the fetch.
        const uint32_t addr = top->mem_addr, wdata = top->mem_wdata;
        const bool re = top->mem_re, we = top->mem_we;
        const uint32_t pc = top->imem_addr;
        const bool fetch_ok = pc < n;
        const uint32_t word = fetch_ok ? mem[pc] : 0;
        top->imem_rdata = word;
        top->mem_rdata = (re && !we && addr < n) ? mem[addr] : 0;
        top->clock = 0;
        eval_low();
        // 2. lw.
        if (top->dmem_re) {
            const uint32_t a = top->dmem_addr;
            if (a >= n) return fault(f, "lw", pc, a, 0);
            if (top->dmem_rdata != mem[a]) {
                top->dmem_rdata = mem[a];
                eval_low();
            }
        }
        record();
        // 3. The program's faults, in the model's order (TinyRISC, then the DMA).
        if (top->imem_re && !fetch_ok) return fault(f, "fetch", pc, pc, 0);
        if (top->illegal) return fault(f, "illegal", pc, pc, word);
        const bool store = top->dmem_store;
        const uint32_t st_addr = top->dmem_addr;
        if (store && st_addr >= n) return fault(f, "sw", pc, st_addr, 0);
        if ((we || re) && addr >= n) return fault(f, we ? "dma-write" : "dma-read", dma_pc, addr, 0);
        const bool issued = top->issued;
        if (issued) {
            c.instructions++;
            if (!(word >> 31) && op(word) == 13) c.loads++;
            if (!(word >> 31) && op(word) == 14) c.stores++;
            c.morpho += word >> 31;
            if (is_dma_op(word)) dma_pc = pc;
        }
        c.stalls[top->stall_cause & 15]++;
        const bool sw = top->dmem_we;
        const uint32_t sw_data = top->dmem_wdata;
        // 4. Rising edge, then the memory writes (the DMA's last: it wins).
        top->clock = 1;
        top->eval();
        if (issued && top->bubble && is_branch(word)) c.taken++;
        if (sw) mem[st_addr] = sw_data;
        if (we) mem[addr] = wdata;
        cycle++;
        return true;
    }
};

bool read_words(std::vector<uint32_t>& out, size_t n) {
    out.resize(n);
    return std::fread(out.data(), 4, n, stdin) == n;
}

void write_words(const uint32_t* w, size_t n) {
    std::fwrite(w, 4, n, stdout);
    std::fflush(stdout);
}

void reply(const std::string& s) {
    std::fputs(s.c_str(), stdout);
    std::fputc('\n', stdout);
    std::fflush(stdout);
}

void run(Harness& h, uint64_t until) {
    Fault f;
    while (!h.top->halted && h.cycle < until) {
        if (!h.step(f)) {
            char b[160];
            std::snprintf(b, sizeof b, "fault %s %llu %u %u %u", f.what,
                          (unsigned long long)f.cycle, f.pc, f.addr, f.word);
            reply(b);
            return;
        }
    }
    reply((h.top->halted ? "halted " : "limit ") + std::to_string(h.cycle));
}

void state(Harness& h) {
    svSetScope(svGetScopeFromName("TOP.harness_top"));
    std::string s = "state " + std::to_string(h.cycle) + " " + std::to_string(h.top->halted);
    for (int k = 0; k < 17; k++) s += " " + std::to_string((uint32_t)h_reg(k));
    const Counters& c = h.c;
    for (uint64_t v : {c.instructions, c.loads, c.stores, c.morpho, c.taken}) s += " " + std::to_string(v);
    for (uint64_t v : c.stalls) s += " " + std::to_string(v);
    reply(s);
}

void peek(uint32_t ram, uint32_t start, uint32_t n) {
    svSetScope(svGetScopeFromName("TOP.harness_top"));
    std::vector<uint32_t> w(n);
    for (uint32_t i = 0; i < n; i++) w[i] = (uint32_t)h_peek(ram, start + i);
    write_words(w.data(), n);
}

}  // namespace

int main(int argc, char** argv) {
    Harness h;
    h.ctx = std::make_unique<VerilatedContext>();
    h.ctx->commandArgs(argc, argv);
    h.top = std::make_unique<Vharness>(h.ctx.get());
    uint32_t entry = argc > 1 ? (uint32_t)std::strtoul(argv[1], nullptr, 0) : 0;
    h.restart(entry);
    reply("ready");
    char line[4096];
    while (std::fgets(line, sizeof line, stdin)) {
        char cmd[32] = {0}, path[4000] = {0};
        unsigned long long a = 0, b = 0, c = 0;
        int k = std::sscanf(line, "%31s %llu %llu %llu", cmd, &a, &b, &c);
        if (k < 1) continue;
        std::string op(cmd);
        std::vector<uint32_t> data;
        if (op == "mem") {
            if (!read_words(h.mem, a)) return 1;
            reply("ok");
        } else if (op == "write") {
            if (!read_words(data, b)) return 1;
            if (a + b > h.mem.size()) {
                reply("error write outside memory");
                continue;
            }
            std::memcpy(h.mem.data() + a, data.data(), 4 * b);
            reply("ok");
        } else if (op == "restart") {
            h.restart((uint32_t)a);
            reply("ok");
        } else if (op == "run") {
            run(h, a);
        } else if (op == "state") {
            state(h);
        } else if (op == "peek") {
            peek((uint32_t)a, (uint32_t)b, (uint32_t)c);
        } else if (op == "dump") {
            if (a + b > h.mem.size()) b = a < h.mem.size() ? h.mem.size() - a : 0;
            write_words(h.mem.data() + a, b);
        } else if (op == "trace") {
            std::sscanf(line, "%31s %3999[^\n]", cmd, path);
            if (h.trace) std::fclose(h.trace);
            h.trace = std::fopen(path, "w");
            reply(h.trace ? "ok" : "error cannot open the trace file");
        } else if (op == "quit") {
            break;
        } else {
            reply("error unknown command " + op);
        }
    }
    if (h.trace) std::fclose(h.trace);
    h.top->final();
    return 0;
}

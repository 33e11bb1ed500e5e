/*
 * QEMU TCG plugin: executed instructions per guest address, for scripts/mcu-measure.sh --per-op.
 *
 * Every translated block gets an execution callback that bumps the block's counter; blocks
 * retranslated at the same address with the same length share one counter. At exit the
 * counters are spread over the blocks' instruction addresses and printed as
 * "pc <hex address> <executions>" lines (to the -D log), one per executed instruction address.
 * The script maps them onto ELF symbol ranges.
 */
#include <glib.h>
#include <inttypes.h>
#include <qemu-plugin.h>

QEMU_PLUGIN_EXPORT int qemu_plugin_version = QEMU_PLUGIN_VERSION;

typedef struct {
    uint64_t executions;
    size_t n;
    uint64_t pcs[];
} Block;

static GHashTable *blocks; /* (start pc, length) -> Block */
static GMutex lock;

static void on_exec(unsigned int vcpu, void *udata)
{
    (void)vcpu;
    ((Block *)udata)->executions++;
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    uint64_t start = qemu_plugin_tb_vaddr(tb);
    uint64_t key = start ^ ((uint64_t)n << 48);
    g_mutex_lock(&lock);
    Block *b = g_hash_table_lookup(blocks, &key);
    if (!b) {
        b = g_malloc0(sizeof(Block) + n * sizeof(uint64_t));
        b->n = n;
        for (size_t i = 0; i < n; i++) {
            b->pcs[i] = qemu_plugin_insn_vaddr(qemu_plugin_tb_get_insn(tb, i));
        }
        uint64_t *k = g_new(uint64_t, 1);
        *k = key;
        g_hash_table_insert(blocks, k, b);
    }
    g_mutex_unlock(&lock);
    qemu_plugin_register_vcpu_tb_exec_cb(tb, on_exec, QEMU_PLUGIN_CB_NO_REGS, b);
}

static void print_counts(qemu_plugin_id_t id, void *p)
{
    (void)id;
    (void)p;
    GHashTable *by_pc = g_hash_table_new_full(g_int64_hash, g_int64_equal, g_free, g_free);
    GHashTableIter it;
    gpointer key, value;
    g_hash_table_iter_init(&it, blocks);
    while (g_hash_table_iter_next(&it, &key, &value)) {
        Block *b = value;
        for (size_t i = 0; i < b->n && b->executions; i++) {
            uint64_t *sum = g_hash_table_lookup(by_pc, &b->pcs[i]);
            if (!sum) {
                uint64_t *k = g_new(uint64_t, 1);
                *k = b->pcs[i];
                sum = g_new0(uint64_t, 1);
                g_hash_table_insert(by_pc, k, sum);
            }
            *sum += b->executions;
        }
    }
    g_hash_table_iter_init(&it, by_pc);
    GString *out = g_string_new(NULL);
    while (g_hash_table_iter_next(&it, &key, &value)) {
        g_string_append_printf(out, "pc %" PRIx64 " %" PRIu64 "\n", *(uint64_t *)key, *(uint64_t *)value);
        if (out->len > 1 << 16) {
            qemu_plugin_outs(out->str);
            g_string_truncate(out, 0);
        }
    }
    qemu_plugin_outs(out->str);
    g_string_free(out, TRUE);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv)
{
    (void)info;
    (void)argc;
    (void)argv;
    blocks = g_hash_table_new_full(g_int64_hash, g_int64_equal, g_free, g_free);
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, print_counts, NULL);
    return 0;
}

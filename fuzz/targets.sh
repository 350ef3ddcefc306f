# Where a target's committed inputs live and how long they may be; sourced by
# fuzz/run.sh and fuzz/cmin.sh with $target set.
#   data:    the crate's tests/data/fuzz, beside the stable test that runs them
#   max_len: the longest input (-max_len); the tests hold the files to it
case $target in
    aggregate_*)
        data=crates/analysis/tests/data/fuzz
        max_len=4096 ;;
    config_toml | checkpoint_decode)
        # The reference parameter file is 4.1 kB; a checkpoint of a
        # 10-particle indentation 5.4 kB.
        data=crates/scenes/tests/data/fuzz
        max_len=8192 ;;
    *)
        echo "unknown fuzz target $target (see fuzz/Cargo.toml)" >&2
        exit 2 ;;
esac

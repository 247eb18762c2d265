# Sourced by a study script that runs in parts, one part a session (studies/*/final/study.sh).
# run <part> <out folder> <main_job.py options...>: examples/main_job.py with the caller's
# $COMMON into $OUT/<folder> and $RUNS/<folder>, when the script's $part is that part or "all";
# it prints the part's wall time since the caller's $start.
run() {
    if [ "$part" = all ] || [ "$part" = "$1" ]; then
        local folder=$2
        shift 2
        python examples/main_job.py "$@" $COMMON --out "$OUT/$folder" --runs "$RUNS/$folder"
        echo "part $part ($folder, seeds $SEEDS) done $(( $(date +%s) - start ))s"
    fi
}

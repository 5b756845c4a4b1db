#!/usr/bin/env bash
# Copies the light part of a finished study into a folder meant for the repository (as
# docs/study): the study's resolved file and summary, each sample's history.csv,
# metadata.json, case.resolved.yaml and sample_stats.json, and the analysis (report.md,
# fits.json, the figures). The ParaView series, checkpoints and logs are left out (tens of
# MB a sample). `python3 scripts/analyze.py DEST --no-configurations` recomputes the analysis from
# it (`entangle analyze` has no such option).
#
#   scripts/publish-study.sh STUDY_OUTDIR DEST
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 STUDY_OUTDIR DEST" >&2
  exit 2
fi
src=$1
dest=$2
for f in study.json study.resolved.yaml analysis/report.md analysis/fits.json; do
  if [ ! -f "$src/$f" ]; then
    echo "$0: $src/$f is missing (run the study and its analysis to the end first)" >&2
    exit 2
  fi
done
mkdir -p "$dest/analysis" "$dest/samples"
cp "$src/study.json" "$src/study.resolved.yaml" "$dest/"
cp "$src/analysis/report.md" "$src/analysis/fits.json" "$dest/analysis/"
cp "$src"/analysis/*.png "$dest/analysis/"
for sample in "$src"/samples/*/; do
  name=$(basename "$sample")
  mkdir -p "$dest/samples/$name"
  for f in history.csv metadata.json case.resolved.yaml sample_stats.json; do
    if [ -f "$sample/$f" ]; then cp "$sample/$f" "$dest/samples/$name/"; fi
  done
done
echo "$dest: $(du -sh "$dest" | cut -f1)"

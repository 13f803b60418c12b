# A track given by a measured receptance table instead of a model. The table here,
# example_measured.csv, is illustrative only: it was generated from the default Timoshenko
# model (see its header). Replace "file" with your own hammer-test table; the path is relative
# to this file's directory. Format: docs/track.md. The table covers 50 Hz to 5 kHz and the
# model refuses frequencies outside it (no extrapolation).
model: table
file: example_measured.csv

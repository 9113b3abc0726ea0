"""Benchmark: the mixed ordinal model against R's ordinal::clmm on the same answers.

    ./dev run python bench/bench_ordinal_mixed.py [--participants 40 200]

For each size, one index's item answers of a simulated study: our fit's time and R's (clmm with
the method and the model without it, as `ordinal_mixed_model` fits both for its likelihood ratio
test; both with the participants', the sentences' and each rating's intercepts; R's time measured inside R, so R's start-up is not counted), their ratio, and how far the
log likelihoods and the largest coefficient differ. Without R only our times are printed.
"""

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path


from analysis import ordinal_mixed_model, simulate_ratings

R_FIT = """
suppressMessages(library(ordinal))
d <- read.csv(commandArgs(TRUE)[1], stringsAsFactors = FALSE)
d$method <- relevel(factor(d$method), ref = "proposed"); d$score <- factor(d$score, ordered = TRUE)
d$rating <- factor(paste(d$participant, d$sentence_id, d$method))
t <- system.time({
  m <- clmm(score ~ method + (1 | participant) + (1 | sentence_id) + (1 | rating), data = d)
  m0 <- clmm(score ~ (1 | participant) + (1 | sentence_id) + (1 | rating), data = d)
})[["elapsed"]]
cat(sprintf("%.12g", c(t, as.numeric(logLik(m)), max(abs(coef(m)[-(1:4)])))), "\\n")
"""


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--participants", type=int, nargs="+", default=[40, 200])
    args = parser.parse_args()
    have_r = shutil.which("Rscript") is not None
    with tempfile.TemporaryDirectory() as folder:
        script = Path(folder) / "fit.R"
        script.write_text(R_FIT)
        for n in args.participants:
            responses = simulate_ratings(participants=n, seed=17)
            answers = responses[responses["index"] == "likeability"][["participant", "sentence_id", "method", "score"]]
            started = time.perf_counter()
            fit = ordinal_mixed_model(answers, reference="proposed")
            ours = time.perf_counter() - started
            s = fit.attrs["settings"]
            line = f"{n} participants, {len(answers):,} answers: ours {ours:.2f} s (converged {s['converged']})"
            if have_r:
                path = Path(folder) / "answers.csv"
                answers.to_csv(path, index=False)
                out = subprocess.run(["Rscript", str(script), str(path)], capture_output=True, text=True, check=True)
                r_time, r_llf, r_largest = map(float, out.stdout.split())
                line += (f"; clmm {r_time:.2f} s ({r_time / ours:.0f}x ours); log likelihood ours - clmm's "
                         f"{s['llf'] - r_llf:+.1e}; largest coefficient {fit['estimate'].abs().max():.5f} vs {r_largest:.5f}")
            print(line, flush=True)
    if not have_r:
        print("R is not installed: clmm was not timed (./dev test installs it where apt-get can)")


if __name__ == "__main__":
    main()

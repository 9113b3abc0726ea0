# R's answers for the data sets in this folder (made by make_reference.py), written to
# expected.csv as rows of (dataset, quantity, value). Needs psych, lme4 and ordinal:
#   apt-get install -y --no-install-recommends r-base-core r-cran-psych r-cran-lme4 r-cran-ordinal
args <- commandArgs(trailingOnly = TRUE)
folder <- if (length(args) > 0) args[1] else "."
out <- if (length(args) > 1) args[2] else file.path(folder, "expected.csv")
suppressMessages({library(psych); library(lme4); library(ordinal)})
rows <- list()
put <- function(dataset, quantity, value) rows[[length(rows) + 1]] <<- data.frame(dataset = dataset, quantity = quantity, value = value)
for (f in sort(list.files(folder, pattern = "^anova_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  d$method <- factor(d$method, levels = unique(d$method))
  s <- summary(aov(score ~ method, data = d))[[1]]
  put(name, "F", s[1, "F value"]); put(name, "df1", s[1, "Df"]); put(name, "df2", s[2, "Df"])
  put(name, "p", s[1, "Pr(>F)"]); put(name, "mse", s[2, "Mean Sq"])
  pw <- pairwise.t.test(d$score, d$method, pool.sd = TRUE, p.adjust.method = "none")$p.value
  for (i in rownames(pw)) for (j in colnames(pw)) if (!is.na(pw[i, j])) put(name, paste0("lsd_p:", j, "|", i), pw[i, j])
}
for (f in sort(list.files(folder, pattern = "^alpha_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f))
  a <- psych::alpha(d, warnings = FALSE)
  put(name, "raw_alpha", a$total$raw_alpha)
}
for (f in sort(list.files(folder, pattern = "^mixed_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  d$method <- relevel(factor(d$method), ref = "proposed")
  m <- lmer(score ~ method + (1 | participant) + (1 | sentence_id), data = d, REML = TRUE)
  cf <- summary(m)$coefficients
  for (term in rownames(cf)) { put(name, paste0("estimate:", term), cf[term, 1]); put(name, paste0("se:", term), cf[term, 2]) }
  vc <- as.data.frame(VarCorr(m))
  for (i in seq_len(nrow(vc))) put(name, paste0("var:", vc$grp[i]), vc$vcov[i])
  put(name, "reml_criterion", REMLcrit(m))
  put(name, "singular", as.numeric(isSingular(m)))
}
for (f in sort(list.files(folder, pattern = "^ordinal_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  d$method <- relevel(factor(d$method), ref = "proposed")
  d$score <- factor(d$score, ordered = TRUE)
  m <- clm(score ~ method, data = d, link = "logit")
  cf <- summary(m)$coefficients
  for (term in rownames(cf)) { put(name, paste0("estimate:", term), cf[term, 1]); put(name, paste0("se:", term), cf[term, 2]) }
  put(name, "logLik", as.numeric(logLik(m)))
}
write.csv(do.call(rbind, rows), out, row.names = FALSE)

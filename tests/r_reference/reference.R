# R's answers for the data sets in this folder (made by make_reference.py), written to
# expected.csv as rows of (dataset, quantity, value). Needs psych, lme4, lmerTest, ordinal and BradleyTerry2:
#   apt-get install -y --no-install-recommends r-base-core r-cran-psych r-cran-lme4 r-cran-lmertest r-cran-ordinal \
#       r-cran-bradleyterry2
args <- commandArgs(trailingOnly = TRUE)
folder <- if (length(args) > 0) args[1] else "."
out <- if (length(args) > 1) args[2] else file.path(folder, "expected.csv")
suppressMessages({library(psych); library(lme4); library(lmerTest); library(ordinal)})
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
  st <- summary(lmerTest::as_lmerModLmerTest(m))$coefficients  # Satterthwaite's df, as lmerTest computes them
  for (term in rownames(st)) { put(name, paste0("df:", term), st[term, "df"]); put(name, paste0("p:", term), st[term, "Pr(>|t|)"]) }
  a <- anova(lmerTest::as_lmerModLmerTest(m))  # the method effect's F with Satterthwaite's denominator df
  put(name, "anova_F", a["method", "F value"]); put(name, "anova_ddf", a["method", "DenDF"])
}
# random slopes for method by participant, one variance per method (uncorrelated: lme4's || written
# with an indicator per method, as a factor needs)
for (f in sort(list.files(folder, pattern = "^(mixed|slopes)_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  d$method <- relevel(factor(d$method), ref = "proposed")
  for (l in levels(d$method)) d[[paste0("d_", l)]] <- as.numeric(d$method == l)
  fm <- as.formula(paste("score ~ method + (1 | participant) + (1 | sentence_id) +",
                         paste0("(0 + d_", levels(d$method), " | participant)", collapse = " + ")))
  m <- lmerTest::lmer(fm, data = d, REML = TRUE, control = lmerControl(check.nobs.vs.nRE = "ignore"))
  put(name, "slopes_reml_criterion", REMLcrit(m)); put(name, "slopes_singular", as.numeric(isSingular(m)))
  st <- summary(m)$coefficients
  for (term in rownames(st)) {
    put(name, paste0("slopes_estimate:", term), st[term, 1]); put(name, paste0("slopes_se:", term), st[term, 2])
    put(name, paste0("slopes_df:", term), st[term, "df"])
  }
  a <- anova(m)
  put(name, "slopes_anova_F", a["method", "F value"]); put(name, "slopes_anova_ddf", a["method", "DenDF"])
  vc <- as.data.frame(VarCorr(m))
  for (i in seq_len(nrow(vc))) put(name, paste0("slopes_var:", ifelse(is.na(vc$var1[i]) | vc$var1[i] == "(Intercept)", vc$grp[i], vc$var1[i])), vc$vcov[i])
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
for (f in sort(list.files(folder, pattern = "^clmm_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  d$method <- relevel(factor(d$method), ref = "proposed")
  d$score <- factor(d$score, ordered = TRUE)
  m <- clmm(score ~ method + (1 | participant) + (1 | sentence_id), data = d, link = "logit")
  cf <- summary(m)$coefficients
  for (term in rownames(cf)) { put(name, paste0("estimate:", term), cf[term, 1]); put(name, paste0("se:", term), cf[term, 2]) }
  vc <- VarCorr(m)
  for (g in names(vc)) put(name, paste0("var:", g), vc[[g]][1, 1])
  put(name, "logLik", as.numeric(logLik(m)))
  m0 <- clmm(score ~ (1 | participant) + (1 | sentence_id), data = d, link = "logit")
  put(name, "lr_chi2", anova(m0, m)$LR.stat[2])
  # with each rating's own intercept (one participant's answers about one video share its impression)
  d$rating <- factor(paste(d$participant, d$sentence_id, d$method))
  m <- clmm(score ~ method + (1 | participant) + (1 | sentence_id) + (1 | rating), data = d, link = "logit")
  cf <- summary(m)$coefficients
  for (term in rownames(cf)) { put(name, paste0("rating_estimate:", term), cf[term, 1]); put(name, paste0("rating_se:", term), cf[term, 2]) }
  vc <- VarCorr(m)
  for (g in names(vc)) put(name, paste0("rating_var:", g), vc[[g]][1, 1])
  put(name, "rating_logLik", as.numeric(logLik(m)))
  m0 <- clmm(score ~ (1 | participant) + (1 | sentence_id) + (1 | rating), data = d, link = "logit")
  put(name, "rating_lr_chi2", anova(m0, m)$LR.stat[2])
}
# d_z's exact interval: the noncentralities of the t statistic, as pt inverted by uniroot
for (case in list(c(0.5, 20), c(-1.2, 8), c(0.05, 200), c(2.5, 5))) {
  t <- case[1] * sqrt(case[2]); df <- case[2] - 1
  bound <- function(prob) uniroot(function(x) pt(t, df, x) - prob, c(t - 20, t + 20), tol = 1e-12)$root / sqrt(case[2])
  key <- paste0(case[1], ",", case[2])
  suppressWarnings({put("d_z_interval", paste0("low:", key), bound(0.975)); put("d_z_interval", paste0("high:", key), bound(0.025))})
}
for (f in sort(list.files(folder, pattern = "^preference_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  lv <- unique(c(d$method_a, d$method_b))  # the methods in the order they first appear, as the toolkit orders them
  first <- match(d$method_a, lv) <= match(d$method_b, lv)
  A <- ifelse(first, d$method_a, d$method_b); B <- ifelse(first, d$method_b, d$method_a)
  pairs <- unique(data.frame(A = A, B = B, stringsAsFactors = FALSE))
  p <- numeric(0)
  for (k in seq_len(nrow(pairs))) {
    here <- A == pairs$A[k] & B == pairs$B[k]
    wa <- sum(d$preferred[here] == pairs$A[k]); wb <- sum(d$preferred[here] == pairs$B[k])
    p[k] <- binom.test(wa, wa + wb, 0.5)$p.value
    put(name, paste0("binom_p:", pairs$A[k], "|", pairs$B[k]), p[k])
  }
  holm <- p.adjust(p, method = "holm")
  for (k in seq_len(nrow(pairs))) put(name, paste0("holm_p:", pairs$A[k], "|", pairs$B[k]), holm[k])
  dd <- d[d$preferred != "none", ]
  loser <- ifelse(dd$preferred == dd$method_a, dd$method_b, dd$method_a)
  bt <- data.frame(player1 = factor(dd$preferred, levels = lv), player2 = factor(loser, levels = lv), win1 = 1, win2 = 0)
  m <- BradleyTerry2::BTm(cbind(win1, win2), player1, player2, data = bt, refcat = lv[1],
                          control = glm.control(epsilon = 1e-14, maxit = 100))
  s <- summary(m)$coefficients
  for (k in rownames(s)) {
    put(name, paste0("bt_est:", sub("^\\.\\.", "", k)), s[k, "Estimate"])
    put(name, paste0("bt_se:", sub("^\\.\\.", "", k)), s[k, "Std. Error"])
  }
}
for (f in sort(list.files(folder, pattern = "^parallel_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  lv <- unique(d$method)
  d$page <- paste(d$participant, d$sentence_id)
  w <- reshape(d[, c("page", "method", "score")], idvar = "page", timevar = "method", direction = "wide")
  p <- numeric(0); names <- character(0)
  for (i in seq_along(lv)) for (j in seq_along(lv)) if (i < j) {
    x <- w[[paste0("score.", lv[i])]]; y <- w[[paste0("score.", lv[j])]]
    p <- c(p, suppressWarnings(wilcox.test(x, y, paired = TRUE, correct = FALSE))$p.value)
    names <- c(names, paste0(lv[i], "|", lv[j]))
  }
  holm <- p.adjust(p, method = "holm")
  for (k in seq_along(p)) { put(name, paste0("wilcox_p:", names[k]), p[k]); put(name, paste0("holm_p:", names[k]), holm[k]) }
}
for (f in sort(list.files(folder, pattern = "^appropriateness_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  lv <- unique(d$method)
  # MAS against 0 on each participant's mean response (a participant's pages are not independent)
  p <- sapply(lv, function(m) { x <- tapply(d$response[d$method == m], d$participant[d$method == m], mean)
    suppressWarnings(wilcox.test(round(x, 9), mu = 0, correct = FALSE))$p.value })
  holm <- p.adjust(p, method = "holm")
  for (k in seq_along(lv)) { put(name, paste0("mas_p:", lv[k]), p[k]); put(name, paste0("mas_holm:", lv[k]), holm[k]) }
  q <- numeric(0); names <- character(0)
  for (i in seq_along(lv)) for (j in seq_along(lv)) if (i < j) {
    q <- c(q, suppressWarnings(wilcox.test(d$response[d$method == lv[i]], d$response[d$method == lv[j]],
                                           correct = FALSE))$p.value)
    names <- c(names, paste0(lv[i], "|", lv[j]))
  }
  qh <- p.adjust(q, method = "holm")
  for (k in seq_along(q)) { put(name, paste0("mw_p:", names[k]), q[k]); put(name, paste0("mw_holm:", names[k]), qh[k]) }
}
for (f in sort(list.files(folder, pattern = "^repeated_.*\\.csv$"))) {
  name <- sub("\\.csv$", "", f)
  d <- read.csv(file.path(folder, f), stringsAsFactors = FALSE)
  lv <- unique(d$method)
  m <- aggregate(score ~ participant + method, data = d, FUN = mean)
  w <- reshape(m, idvar = "participant", timevar = "method", direction = "wide")
  w <- w[complete.cases(w), ]  # listwise: who rated every method
  Y <- as.matrix(w[, paste0("score.", lv)])
  fit <- lm(Y ~ 1)
  a <- anova(fit, X = ~1, test = "Spherical")
  put(name, "F", a$F[1]); put(name, "df1", a$`num Df`[1]); put(name, "df2", a$`den Df`[1])
  put(name, "p", a$`Pr(>F)`[1]); put(name, "p_gg", a$`G-G Pr`[1]); put(name, "p_hf", a$`H-F Pr`[1])
  e <- stats:::sphericity(SSD(fit), X = ~1)  # the epsilons anova.mlm uses (it prints them only)
  put(name, "eps_gg", e$GG.eps); put(name, "eps_hf", min(1, e$HF.eps))
  mt <- mauchly.test(fit, X = ~1)
  put(name, "mauchly_w", mt$statistic); put(name, "mauchly_p", mt$p.value)
  long <- data.frame(participant = factor(rep(w$participant, length(lv))), method = factor(rep(lv, each = nrow(w)), levels = lv),
                     score = as.vector(Y))
  s <- summary(aov(score ~ method + Error(participant / method), data = long))[["Error: participant:method"]][[1]]
  put(name, "aov_F", s[1, "F value"])
  p <- numeric(0); names <- character(0)
  for (i in seq_along(lv)) for (j in seq_along(lv)) if (i < j) {
    t <- t.test(Y[, i], Y[, j], paired = TRUE)
    p <- c(p, t$p.value); names <- c(names, paste0(lv[i], "|", lv[j]))
    put(name, paste0("ci_low:", lv[i], "|", lv[j]), t$conf.int[1]); put(name, paste0("ci_high:", lv[i], "|", lv[j]), t$conf.int[2])
  }
  holm <- p.adjust(p, method = "holm")
  for (k in seq_along(p)) { put(name, paste0("paired_p:", names[k]), p[k]); put(name, paste0("paired_holm:", names[k]), holm[k]) }
  tk <- TukeyHSD(aov(score ~ method + participant, data = long), "method")$method  # rows "B-A"
  for (i in seq_along(lv)) for (j in seq_along(lv)) if (i < j) put(name, paste0("tukey_p:", lv[i], "|", lv[j]), tk[paste0(lv[j], "-", lv[i]), "p adj"])
}
write.csv(do.call(rbind, rows), out, row.names = FALSE)

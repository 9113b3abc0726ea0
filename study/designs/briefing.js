  // The briefing around a design's rated pages (`study/briefing.py`; `runSteps` puts them in
  // order): a welcome with the estimated time and what the participant needs, information and
  // consent, the sound check, then (after the design's practice and rated pages) the debrief. Its
  // inputs are named "briefing_...": the page's own, never saved or submitted. `leave(reason)`
  // ends the session ("no_consent", "screened_out").
  function sha256Hex(text) {  // SHA-256 of an ASCII text, in hex (the sound check's answers; no secure context needed)
    var K = [], H = [], primes = 0, n = 2;
    function frac(x) { return ((x - Math.floor(x)) * 4294967296) | 0; }
    while (primes < 64) {
      var prime = true;
      for (var d = 2; d * d <= n; d++) { if (n % d === 0) { prime = false; break; } }
      if (prime) { if (primes < 8) { H[primes] = frac(Math.sqrt(n)); } K[primes++] = frac(Math.cbrt(n)); }
      n++;
    }
    var bytes = [];
    for (var i = 0; i < text.length; i++) { bytes.push(text.charCodeAt(i) & 255); }
    var bits = bytes.length * 8;
    bytes.push(128);
    while (bytes.length % 64 !== 56) { bytes.push(0); }
    for (i = 7; i >= 0; i--) { bytes.push(i > 3 ? 0 : (bits >>> (i * 8)) & 255); }
    function rotr(x, r) { return (x >>> r) | (x << (32 - r)); }
    for (var block = 0; block < bytes.length; block += 64) {
      var w = [], h = H.slice();
      for (i = 0; i < 64; i++) {
        if (i < 16) {
          w[i] = (bytes[block + 4 * i] << 24) | (bytes[block + 4 * i + 1] << 16) | (bytes[block + 4 * i + 2] << 8)
                 | bytes[block + 4 * i + 3];
        } else {
          var s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >>> 3);
          var s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >>> 10);
          w[i] = (w[i - 16] + s0 + w[i - 7] + s1) | 0;
        }
        var t1 = (h[7] + (rotr(h[4], 6) ^ rotr(h[4], 11) ^ rotr(h[4], 25)) + ((h[4] & h[5]) ^ (~h[4] & h[6]))
                  + K[i] + w[i]) | 0;
        var t2 = ((rotr(h[0], 2) ^ rotr(h[0], 13) ^ rotr(h[0], 22)) + ((h[0] & h[1]) ^ (h[0] & h[2]) ^ (h[1] & h[2]))) | 0;
        h = [(t1 + t2) | 0, h[0], h[1], h[2], (h[3] + t1) | 0, h[4], h[5], h[6]];
      }
      for (i = 0; i < 8; i++) { H[i] = (H[i] + h[i]) | 0; }
    }
    return H.map(function (x) { return ("00000000" + (x >>> 0).toString(16)).slice(-8); }).join("");
  }
  function paragraphs(page, text) {  // a text's paragraphs (split at blank lines), each as text
    String(text || "").split(/\n\s*\n/).forEach(function (p) {
      if (p.trim()) { page.appendChild(element("p", {}, p.trim())); }
    });
  }
  function deviceOf(agent) {  // as the study server names the browser's device (`device_of`)
    return /iPhone|iPod|Android.*Mobile|Mobile.*Firefox|Windows Phone|\bMobi\b/.test(agent) ? "mobile"
      : /iPad|Android(?!.*Mobile)|Tablet/.test(agent) ? "tablet" : "desktop";
  }
  function briefingPages(brief, leave) {
    var before = [], after = [];
    function section(kind, title) {
      var page = element("section", {"class": "step briefing", "data-kind": kind});
      page.appendChild(element("h2", {}, title));
      page.briefing = true;
      return page;
    }
    var device = deviceOf(navigator.userAgent);
    if (brief.devices.length && brief.devices.indexOf(device) < 0) {  // said before anything else (a page the platform hosts)
      var wrong = section("device", "This study needs a larger screen");
      wrong.appendChild(element("p", {}, "This study runs on a " + brief.devices.join(" or a ") + " only, and this "
                                         + "browser is on a " + device + ": its pages need a larger screen."));
      wrong.appendChild(element("p", {}, "Please return the task (\u201cReturn\u201d) and take part from a computer if "
                                         + "you can; nothing here counts against you."));
      return {before: [wrong], after: [], blocked: true};
    }
    var welcome = section("welcome", "Welcome");
    welcome.appendChild(element("p", {}, "In this study you watch short videos of an animated figure speaking and "
                                         + "answer questions about its gestures."));
    welcome.appendChild(element("p", {"class": "estimate"}, "It takes about " + brief.minutes + " minute"
                                + (brief.minutes === 1 ? "" : "s") + "."));
    var needs = [];
    if (brief.devices.length && brief.devices.indexOf("mobile") < 0) {
      needs.push("a computer (a desktop or a laptop)" + (brief.devices.indexOf("tablet") >= 0 ? " or a tablet" : "")
                 + ": the videos are shown side by side or large");
    }
    if (brief.sound) { needs.push("sound: headphones or speakers, and a quiet place (a sound check comes first)"); }
    needs.push("to stay on this page while a video plays: a video pauses while the page is hidden");
    welcome.appendChild(element("p", {}, "You need:"));
    var list = welcome.appendChild(element("ul"));
    needs.forEach(function (need) { list.appendChild(element("li", {}, need)); });
    paragraphs(welcome, brief.welcome);
    welcome.appendChild(element("p", {"class": "note"}, "Your answers are saved as you go: if the page reloads, "
                                                       + "you continue where you were."));
    before.push(welcome);

    if (brief.consent) {
      var consent = section("consent", "Information and consent");
      paragraphs(consent, brief.consent);
      var group = element("div", {"class": "choices", role: "radiogroup", "aria-label": "Do you agree to take part?"});
      [["yes", "I have read this and agree to take part"], ["no", "I do not agree: end the study now"]]
        .forEach(function (option) {
          var label = element("label", {"class": "option"});
          label.appendChild(element("input", {type: "radio", name: "briefing_consent", value: option[0]}));
          label.appendChild(document.createTextNode(option[1]));
          group.appendChild(label);
        });
      consent.appendChild(group);
      consent.check = function (report) {
        var chosen = group.querySelector("input:checked");
        group.classList.toggle("open", !chosen && (report || group.classList.contains("open")));
        if (!chosen) { return "Please choose whether you agree to take part."; }
        if (chosen.value === "no") {
          if (report) { leave("no_consent"); }
          return "You chose not to take part: the study ends here.";
        }
        return "";
      };
      before.push(consent);
    }

    if (brief.audio && brief.audio.length) {
      var sound = section("audio", "Sound check");
      sound.appendChild(element("p", {}, "Put on headphones or turn on your speakers. Press Play: a voice says four "
                                         + "digits. Then type them in the box below, as numbers (for example 5 2 8 1)."));
      var clip = element("audio", {preload: "none"}), tries = 0, played = false;
      var controls = sound.appendChild(element("div", {"class": "clip"}));
      var play = controls.appendChild(element("button", {type: "button", "class": "play-clip"}, "Play the digits"));
      var status = controls.appendChild(element("span", {"class": "note", "aria-live": "polite"}, ""));
      sound.appendChild(clip);
      var label = element("label", {"for": "briefing_digits"}, "The four digits you heard:");
      sound.appendChild(element("p")).appendChild(label);
      var typed = element("input", {type: "text", id: "briefing_digits", name: "briefing_digits", inputmode: "numeric",
                                    autocomplete: "off", maxlength: "12", disabled: "", "class": "digits"});
      sound.appendChild(typed);
      function use(k) {  // try k's clip
        clip.src = brief.audio[k].url;
        played = false;
        typed.value = "";
        typed.disabled = true;
        play.textContent = "Play the digits";
        status.textContent = k ? "Four other digits: your last try." : "";
      }
      play.addEventListener("click", function () {
        clip.currentTime = 0;
        var started = clip.play();
        status.textContent = "Playing\u2026";
        if (started && started.catch) {
          started.catch(function () { status.textContent = "The sound could not start: press Play again."; });
        }
      });
      clip.addEventListener("ended", function () {
        played = true;
        typed.disabled = false;
        play.textContent = "Play again";
        status.textContent = "Now type the digits.";
        typed.focus();
        sound.dispatchEvent(new Event("change", {bubbles: true}));  // a message asking to play goes now
      });
      clip.addEventListener("error", function () { status.textContent = "The sound could not load: press Play again."; });
      sound.addEventListener("shown", function () { if (!clip.getAttribute("src")) { use(0); } });
      sound.check = function (report) {
        if (!played) { return "Please press Play and listen to the four digits first."; }
        var digits = typed.value.normalize("NFKC").replace(/[^0-9]/g, "");
        if (digits.length !== 4) { return "Please type the four digits you heard (" + digits.length + " so far)."; }
        if (!report) { return ""; }
        if (sha256Hex(brief.audio[tries].salt + digits) === brief.audio[tries].sha256) { return ""; }
        tries += 1;
        if (tries >= brief.audio.length) {
          leave("screened_out");
          return "Those were not the digits, so the sound check did not pass: this study needs sound, and ends here.";
        }
        use(tries);
        return "Those were not the digits. Press Play to hear four other digits and try once more.";
      };
      before.push(sound);
    }

    if (brief.debrief) {
      var debrief = section("debrief", "Thank you");
      paragraphs(debrief, brief.debrief);
      debrief.appendChild(element("p", {"class": "instruction"}, "Press Submit to send your answers."));
      after.push(debrief);
    }
    return {before: before, after: after};
  }
  // The session's end without its answers (declined, or the sound check failed): sent to the
  // server's `leave` address where the page has one (it sends the participant on as their
  // platform says), else said on the page (the platform's own page: return the task there).
  function leaveStudy(form, data, reason, preview) {
    var steps = document.getElementById("steps");
    var said = reason === "no_consent" ? "You chose not to take part, so the study ends here. Thank you for your time."
                                       : "The sound check did not pass, so this study, which needs sound, ends here.";
    if (data.leave && !preview) {
      var out = element("form", {method: "post", action: data.leave});
      ["token", "slot", "batch"].forEach(function (name) {
        if (form.elements[name]) { out.appendChild(hidden(name, form.elements[name].value)); }
      });
      out.appendChild(hidden("reason", reason));
      document.body.appendChild(out);
      out.submit();
      return;
    }
    steps.textContent = "";
    var end = element("section", {"class": "step current", "data-kind": "left"});
    end.appendChild(element("h2", {}, "The study ends here"));
    end.appendChild(element("p", {}, said));
    end.appendChild(element("p", {}, preview ? "(This is a preview: a participant would leave the study here.)"
                                             : "Please return this task on the platform you came from (\u201cReturn\u201d); "
                                               + "nothing here counts against you."));
    steps.appendChild(end);
    document.getElementById("next").hidden = true;
    document.getElementById("error").textContent = "";
  }

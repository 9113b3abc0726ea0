  // What every design's page shares: its data (the slot's plan, URL-safe base64 JSON, in the
  // script element "page-data"), elements made from it (text always set as text: nothing from the
  // data is parsed as HTML), and the pages shown one at a time (`runSteps`).
  function pageData() {
    var raw = document.getElementById("page-data").textContent.trim();
    return JSON.parse(new TextDecoder().decode(Uint8Array.from(atob(raw.replace(/-/g, "+").replace(/_/g, "/")),
                                                               function (c) { return c.charCodeAt(0); })));
  }
  function element(tag, attributes, text) {
    var node = document.createElement(tag);
    Object.keys(attributes || {}).forEach(function (key) { node.setAttribute(key, attributes[key]); });
    if (text !== undefined) { node.textContent = text; }
    return node;
  }
  function listed(items) {  // "A", "A and B", "A, B and C"
    return items.length > 1 ? items.slice(0, -1).join(", ") + " and " + items[items.length - 1] : items.join("");
  }
  function hidden(name, value) { return element("input", {type: "hidden", name: name, value: value}); }
  // The form's fields as they were saved (`answers`: name -> value): a choice checked again, a
  // slider moved to its value (its "input" heard, as if moved by hand), every other value set.
  function restoreAnswers(form, answers) {
    Array.prototype.forEach.call(form.elements, function (input) {
      if (!input.name || !Object.prototype.hasOwnProperty.call(answers, input.name)) { return; }
      if (input.type === "radio" || input.type === "checkbox") {
        input.checked = input.value === answers[input.name];
      } else if (input.type !== "button") {
        input.value = answers[input.name];
        if (input.type === "range") { input.dispatchEvent(new Event("input", {bubbles: true})); }
      }
    });
  }
  // The session's pages into the form's #steps, one shown at a time: the briefing's first pages
  // (`briefingPages`, where the page data has a `briefing`), the design's `practice` pages, its
  // rated `pages`, the debrief. #next moves on once the page's check (a briefing page's own, else
  // `check(page, report)`) says nothing is left ("" ; else what is, said in #error and, with
  // `report`, marked on the page); a message goes as soon as what it asked for is done. Each page
  // hears "shown" and "leaving" (and "restored": finished before a reload); the last one's button
  // submits the form (never in a `preview`). Where the page data names a `progress` address, each
  // page finished sends the answers so far there, and `resume` (the first page not finished, the
  // answers before it) starts the page where the participant was. The videos of a page
  // (`page.videos`, players) load when it or the page before it shows (`deliver`). Fields named
  // "briefing_..." or "practice_..." are the page's own: never saved or submitted.
  function runSteps(form, pages, check, preview, data, practice) {
    var steps = document.getElementById("steps"), error = document.getElementById("error");
    var next = document.getElementById("next"), current = 0, left = false;
    var brief = data && data.briefing ? briefingPages(data.briefing, function (reason) {
      left = true;
      leaveStudy(form, data, reason, preview);
    }) : {before: [], after: []};
    (practice || []).forEach(function (page) {
      page.insertBefore(element("p", {"class": "notice practice-note"}, "A practice page, to see how the pages work: "
                                  + "its answers are not kept."), page.children[1] || null);
    });
    pages = brief.blocked ? brief.before : brief.before.concat(practice || [], pages, brief.after);
    next.hidden = !!brief.blocked;  // a device the study does not run on: nothing to go on to
    pages.forEach(function (page) { steps.appendChild(page); });
    var own = /^(briefing|practice)_/;
    function save(index) {
      if (!data || !data.progress || preview) { return; }
      var body = new URLSearchParams();
      new FormData(form).forEach(function (value, name) { if (!own.test(name)) { body.append(name, value); } });
      body.set("page", String(index));
      // kept alive: the participant may close the tab at once; a lost save costs only a page again
      fetch(data.progress, {method: "POST", body: body, keepalive: true, credentials: "same-origin"})
        .catch(function () { return null; });
    }
    function checked(page, report) {  // a briefing page's own check (none: nothing to do), else the design's
      return page.briefing ? (page.check ? page.check(report) : "") : check(page, report);
    }
    var wantVideos = deliver(pages.map(function (page) { return page.videos || []; }));
    function show(index) {
      pages.forEach(function (page, k) { page.classList.toggle("current", k === index); });
      pages[index].dispatchEvent(new Event("shown"));
      wantVideos(index);
      next.textContent = index === pages.length - 1 ? "Submit" : "Next";
      error.textContent = "";
      window.scrollTo(0, 0);
    }
    function recheck() {
      if (error.textContent && !left) { error.textContent = checked(pages[current], false); }
    }
    steps.addEventListener("change", recheck);
    steps.addEventListener("input", recheck);
    next.addEventListener("click", function () {
      // a platform's preview stops here; a demo's walkthrough goes through the pages but submits nothing
      if (preview && !(data && data.walkthrough && current < pages.length - 1)) {
        error.textContent = data && data.walkthrough ? "This is a preview: it submits nothing."
                                                     : "This is a preview. Accept the task to start.";
        return;
      }
      var problem = checked(pages[current], true);
      if (left) { return; }
      error.textContent = problem;
      if (problem) { return; }
      pages[current].dispatchEvent(new Event("leaving"));
      if (current === pages.length - 1) {
        Array.prototype.forEach.call(form.elements, function (input) {
          if (own.test(input.name || "")) { input.disabled = true; }
        });
        next.disabled = true;
        form.submit();
        return;
      }
      current += 1;
      save(current);
      show(current);
    });
    var resume = data && data.resume && !preview ? data.resume : null;
    if (resume && resume.page > 0 && resume.page < pages.length) {
      for (var k = 0; k < resume.page; k++) { pages[k].dispatchEvent(new Event("restored")); }  // unlocked first
      restoreAnswers(form, resume.answers || {});
      current = resume.page;
    }
    show(current);
  }

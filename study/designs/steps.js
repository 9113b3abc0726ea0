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
  function hidden(name, value) { return element("input", {type: "hidden", name: name, value: value}); }
  // `pages` into the form's #steps, one shown at a time; #next moves on once `check(page, report)`
  // says nothing is left ("" ; else what is, said in #error and, with `report`, marked on the
  // page); a message goes as soon as what it asked for is done. Each page hears "shown" and
  // "leaving"; the last one's button submits the form (never in a `preview`).
  function runSteps(form, pages, check, preview) {
    var steps = document.getElementById("steps"), error = document.getElementById("error");
    var next = document.getElementById("next"), current = 0;
    pages.forEach(function (page) { steps.appendChild(page); });
    function show(index) {
      pages.forEach(function (page, k) { page.classList.toggle("current", k === index); });
      pages[index].dispatchEvent(new Event("shown"));
      next.textContent = index === pages.length - 1 ? "Submit" : "Next";
      error.textContent = "";
      window.scrollTo(0, 0);
    }
    function recheck() {
      if (error.textContent) { error.textContent = check(pages[current], false); }
    }
    steps.addEventListener("change", recheck);
    steps.addEventListener("input", recheck);
    next.addEventListener("click", function () {
      if (preview) { error.textContent = "This is a preview. Accept the task to start."; return; }
      var problem = check(pages[current], true);
      error.textContent = problem;
      if (problem) { return; }
      pages[current].dispatchEvent(new Event("leaving"));
      if (current === pages.length - 1) { next.disabled = true; form.submit(); return; }
      current += 1;
      show(current);
    });
    show(0);
  }

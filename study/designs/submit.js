  // Where the form goes, from the platform's submit target in the page data (`submit`):
  // `action` with {NAME} taken from the page address's parameter NAME (else `defaults`), the
  // form's hidden `fields` copied from the address's parameters, its fixed `values` (the batch's
  // id), and `preview`: the parameters
  // whose value (none counts as "") means the page is only a preview. An address from the page's
  // parameters goes nowhere but https, this page's own server, or this machine (a pilot): a
  // crafted link cannot make the form run script or post elsewhere in the clear.
  function setUpSubmission(form, submit) {
    var params = new URLSearchParams(window.location.search);
    var action = submit.action.replace(/\{(\w+)\}/g, function (_, name) {
      return (params.get(name) || (submit.defaults || {})[name] || "").replace(/\/$/, "");
    });
    var safe = /^(https:\/\/|\/(?!\/)|http:\/\/(127\.0\.0\.1|localhost)(:\d+)?\/)/.test(action);
    form.action = safe ? action : "";
    if (!safe) { return true; }  // no safe place to send it: a preview
    function add(name, value) {
      var input = document.createElement("input");
      input.type = "hidden";
      input.name = name;
      input.value = value;
      form.appendChild(input);
    }
    Object.keys(submit.fields || {}).forEach(function (name) { add(name, params.get(submit.fields[name]) || ""); });
    Object.keys(submit.values || {}).forEach(function (name) { add(name, String(submit.values[name])); });
    return Object.keys(submit.preview || {}).some(function (name) {
      return submit.preview[name].indexOf(params.get(name) || "") >= 0;
    });
  }

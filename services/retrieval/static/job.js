// A running job's page: refresh its status and fitness curve every second (a file of its own:
// the Content-Security-Policy allows no inline script).
(function () {
  var live = document.getElementById("live");
  if (live.dataset.finished === "1") return;
  var timer = setInterval(function () {
    fetch(location.pathname + "/live", {credentials: "same-origin"}).then(function (r) {
      if (!r.ok) { clearInterval(timer); return; }
      var done = r.headers.get("X-Job-Finished") === "1";
      return r.text().then(function (html) {
        live.innerHTML = html;
        if (done) { clearInterval(timer); location.reload(); }
      });
    });
  }, 1000);
})();

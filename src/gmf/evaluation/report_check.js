// SPDX-License-Identifier: MIT
// The self-check of every gmf HTML report (html_report.hpp), first in its <head>: it records
// script errors and images that fail to decode, and once the page has loaded it counts the 3-D
// views that drew. A report with a problem says so in a banner at its top, and the result is
// also left on <html data-report-check="{...}"> for tests that open the report in a browser.
(function () {
  "use strict";
  var errors = [];
  window.addEventListener("error", function (e) {
    var t = e.target;
    if (t && t !== window && t.tagName) errors.push("could not load a " + t.tagName.toLowerCase());
    else errors.push(String(e.message || e));
  }, true);
  window.addEventListener("load", function () {
    var images = document.images, broken = 0;
    for (var i = 0; i < images.length; ++i)
      if (!images[i].complete || images[i].naturalWidth === 0) ++broken;
    var viewers = document.querySelectorAll(".gmf-viewer"), drawn = 0, covered = [];
    for (var v = 0; v < viewers.length; ++v) {
      var n = viewers[v].gmfCoveredPixels ? viewers[v].gmfCoveredPixels() : 0;
      covered.push(n);
      if (Number(viewers[v].getAttribute("data-drawn")) > 0 && n > 0) ++drawn;
    }
    var result = {errors: errors, images: images.length, broken_images: broken,
                  viewers: viewers.length, viewers_drawn: drawn, viewer_pixels: covered};
    document.documentElement.setAttribute("data-report-check", JSON.stringify(result));
    var problems = errors.slice();
    if (broken) problems.push(broken + " of " + images.length + " images did not load");
    if (drawn < viewers.length) problems.push((viewers.length - drawn) + " 3-D views did not draw");
    if (problems.length) {
      var banner = document.createElement("div");
      banner.className = "report-problem";
      banner.textContent = "This report has a problem: " + problems.join("; ");
      document.body.insertBefore(banner, document.body.firstChild);
    }
  });
})();

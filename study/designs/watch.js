  // Watched time: the video's own time advanced while it played at normal speed, written to
  // `watchedField`; each play counted in `playsField`; `ended` runs when it has played to its end.
  // The speed is held at 1 (a speed-watcher's 16x is undone at once), a jump ahead is pulled
  // back, and only steps of an ordinary playback (under 1.5 s between two updates) count.
  function watchVideo(video, watchedField, playsField, ended) {
    var furthest = 0, last = null, watched = 0;
    function count() {
      var now = video.currentTime;
      if (last !== null && !video.seeking && video.playbackRate === 1 && now > last && now - last < 1.5) {
        watched += now - last;
      }
      last = now;
      furthest = Math.max(furthest, now);
      watchedField.value = Math.min(watched, video.duration || watched).toFixed(1);
    }
    video.addEventListener("ratechange", function () {
      if (video.playbackRate !== 1) { video.playbackRate = 1; }
      if (video.defaultPlaybackRate !== 1) { video.defaultPlaybackRate = 1; }
    });
    video.addEventListener("timeupdate", count);
    video.addEventListener("seeking", function () {
      if (video.currentTime > furthest + 0.5) { video.currentTime = furthest; }
    });
    video.addEventListener("seeked", function () { last = video.currentTime; });
    video.addEventListener("play", function () {
      playsField.value = String(Number(playsField.value) + 1);
      last = video.currentTime;
    });
    video.addEventListener("pause", count);
    video.addEventListener("ended", function () {
      count();
      ended();
    });
  }

  // The videos of every design's page: a player of our own (`player`), the count of what was
  // watched (`watchVideo`), and the order the videos download in (`deliver`).
  //
  // The player has no native controls: its Play/Pause button and the picture (a click or a tap)
  // play and pause it (one video plays at a time: starting one pauses the others, so a page of
  // several takes as long as all of them); its bar shows how far it played and goes back (never ahead of what was
  // watched); its sound button turns the sound on and off (none where the design plays the
  // motion alone). The video's source is set only when `deliver` asks for it, so a page never
  // downloads the whole session at once; until enough of it has arrived to play to its end
  // without stopping, the player says it is loading, and if it stops for data anyway it says so.
  var PLAYERS = [];
  function clock() { return (window.performance && performance.now ? performance.now() : Date.now()) / 1000; }
  function minutes(seconds) {
    seconds = Math.max(0, Math.floor(seconds || 0));
    return Math.floor(seconds / 60) + ":" + String(seconds % 60).padStart(2, "0");
  }
  // `url`: the video; `name`: what the buttons call it ("video A"); `sound`: whether the design
  // plays its speech (else the video stays muted). Returns {box, video, load, loaded}.
  function player(url, name, sound) {
    var box = element("div", {"class": "player"});
    var screen = element("div", {"class": "screen"});
    var video = element("video", {playsinline: "", preload: "none", disablepictureinpicture: "",
                                  "aria-label": name});
    var overlay = element("div", {"class": "overlay", role: "status"}, "Waiting for the video to load\u2026");
    screen.appendChild(video);
    screen.appendChild(overlay);
    var bar = element("div", {"class": "controls"});
    var play = element("button", {type: "button", "class": "play", disabled: ""}, "Play");
    var track = element("div", {"class": "track", title: "You can go back, not ahead"});
    var done = element("div", {"class": "done"}), head = element("div", {"class": "head"});
    track.appendChild(done);
    track.appendChild(head);
    var time = element("span", {"class": "time"}, "0:00");
    bar.appendChild(play);
    bar.appendChild(track);
    bar.appendChild(time);
    var mute = null;
    if (sound) {
      mute = element("button", {type: "button", "class": "sound"}, "Mute");
      bar.appendChild(mute);
      mute.addEventListener("click", function () {
        if (video.volume === 0) { video.volume = 1; }
        video.muted = !video.muted;
      });
      video.addEventListener("volumechange", function () {
        mute.textContent = video.muted || video.volume === 0 ? "Unmute" : "Mute";
      });
    } else {  // the motion alone: the sound stays off
      video.muted = true;
      video.setAttribute("muted", "");
      video.addEventListener("volumechange", function () { if (!video.muted) { video.muted = true; } });
      bar.appendChild(element("span", {"class": "nosound"}, "No sound"));
    }
    box.appendChild(screen);
    box.appendChild(bar);
    var state = {ready: false, loaded: false, asked: false, furthest: 0};
    function say(text) { overlay.textContent = text; overlay.hidden = !text; }
    function toggle() {
      if (!state.ready) { return; }
      if (video.paused || video.ended) { video.play(); } else { video.pause(); }
    }
    play.addEventListener("click", toggle);
    video.addEventListener("click", toggle);  // a click or a tap on the picture
    video.addEventListener("play", function () {  // one video at a time: the others pause (as HEMVIP's pages)
      play.textContent = "Pause";
      say("");
      PLAYERS.forEach(function (other) { if (other.video !== video && !other.video.paused) { other.video.pause(); } });
    });
    video.addEventListener("pause", function () { play.textContent = video.ended ? "Play again" : "Play"; });
    video.addEventListener("ended", function () { play.textContent = "Play again"; });
    track.addEventListener("click", function (event) {  // back to a point already watched
      var box = track.getBoundingClientRect(), to = (event.clientX - box.left) / box.width * (video.duration || 0);
      if (to <= state.furthest) { video.currentTime = Math.max(0, to); }
    });
    function showTime() {
      var duration = video.duration || 0;
      time.textContent = minutes(video.currentTime) + " / " + minutes(duration);
      if (duration) {
        head.style.left = (100 * video.currentTime / duration) + "%";
        done.style.width = (100 * Math.min(state.furthest, duration) / duration) + "%";
      }
    }
    video.addEventListener("timeupdate", showTime);
    video.addEventListener("loadedmetadata", showTime);
    // Playable once the rest will arrive before it is needed: all of it, or, from the rate at
    // which it arrives (seconds of video per second), what is here covers the time the rest
    // takes, with up to two seconds to spare; or once the browser stops fetching ahead by itself
    // (`suspend`: it holds what it needs to play on).
    var firstSeen = null, firstBuffered = 0;
    function buffered() {
      var ranges = video.buffered;
      return ranges.length ? ranges.end(ranges.length - 1) : 0;
    }
    function progress() {
      var duration = video.duration, have = buffered(), now = clock();
      if (!duration) { return; }
      if (firstSeen === null) { firstSeen = now; firstBuffered = have; }
      var rate = now - firstSeen > 1 ? (have - firstBuffered) / (now - firstSeen) : 0;
      state.loaded = state.loaded || have >= duration - 0.05;
      // playing from the start, the rest arrives in (duration - have) / rate seconds: before
      // playing reaches it, with `spare` seconds to spare
      var spare = Math.min(2, duration / 4);
      var enough = state.loaded || (rate > 0 && have >= spare && have >= duration - rate * (duration - spare));
      if (enough && !state.ready) {
        state.ready = true;
        play.disabled = false;
        say("");
      } else if (!state.ready) {
        say("Loading the video: " + Math.floor(100 * have / duration) + "%");
      }
      if (state.loaded) { box.dispatchEvent(new Event("loaded")); }
    }
    ["progress", "loadedmetadata", "canplay", "canplaythrough", "durationchange"].forEach(function (kind) {
      video.addEventListener(kind, progress);
    });
    video.addEventListener("waiting", function () {  // it stopped for data: said, not a frozen frame
      say("The connection is slow: the video goes on by itself in a moment.");
    });
    video.addEventListener("playing", function () { say(""); });
    video.addEventListener("suspend", function () {  // the browser stopped fetching: it has what it wants
      if (!buffered()) { return; }
      state.loaded = true;
      if (!state.ready) { state.ready = true; play.disabled = false; say(""); }
      box.dispatchEvent(new Event("loaded"));
    });
    video.addEventListener("error", function () {
      state.loaded = true;
      say("This video did not load. Please reload the page; if it happens again, tell the researchers.");
      box.dispatchEvent(new Event("loaded"));  // the next one's turn
    });
    document.addEventListener("visibilitychange", function () {  // away from the page: it waits
      if (document.hidden && !video.paused) {
        video.pause();
        say("Paused while the page was hidden: press Play to go on.");
      }
    });
    function load() {
      if (state.asked) { return; }
      state.asked = true;
      video.preload = "auto";
      video.src = url;
      say("Loading the video\u2026");
    }
    var made = {box: box, video: video, load: load, state: state, say: say};
    PLAYERS.push(made);
    return made;
  }
  // Each page's videos, loaded one after another in the order wanted: the shown page's first, then
  // the next page's while the participant answers. `pageVideos`: one list of players per page;
  // call the returned function with the index of the page now shown.
  function deliver(pageVideos) {
    var current = 0, busy = null;
    function next() {
      var ahead = current + 1;  // the next page that has videos
      while (ahead < pageVideos.length && !(pageVideos[ahead] || []).length) { ahead += 1; }
      var wanted = (pageVideos[current] || []).concat(pageVideos[ahead] || []);
      if (busy && !busy.state.loaded && wanted.indexOf(busy) >= 0) { return; }  // one at a time
      busy = null;
      for (var k = 0; k < wanted.length; k++) {
        if (!wanted[k].state.asked) {
          busy = wanted[k];
          busy.box.addEventListener("loaded", next, {once: true});
          busy.load();
          return;
        }
      }
    }
    return function (index) { current = index; next(); };
  }
  // Watched time: the video's own time advanced while it played at normal speed, with the page in
  // view and (`needsSound`) its sound on, written to `fields.watched`; each play counted in
  // `fields.plays`; the time it played with the page hidden in `fields.hidden` and without sound
  // in `fields.muted` (neither counts as watched); `ended` runs when it has been watched to its end.
  // A step of the video's time counts only as far as the clock moved meanwhile (an ordinary
  // playback's; a click on a timeline, a key or a script setting `currentTime` moves the video's
  // time, not the clock), and only the time so watched moves the furthest point: a jump ahead of it
  // is pulled back (`seeking`, and a jump seen first by `timeupdate`, which Chromium sends before
  // `seeking`), and an end reached any other way than by watching is no end: the video goes back to
  // where watching stopped. The speed is held at 1 (a speed-watcher's 16x is undone at once).
  function watchVideo(made, fields, ended, needsSound) {
    var video = made.video, state = made.state;
    var last = null, lastClock = null, watched = 0, hidden = 0, muted = 0, SLACK = 0.25;
    function back() {  // to the furthest point watched, unless the video is there already
      if (video.currentTime > state.furthest + SLACK) { video.currentTime = state.furthest; }
    }
    function silent() { return needsSound && (video.muted || video.volume === 0); }
    function count() {
      var time = video.currentTime, now = clock();
      if (last !== null && !video.seeking && video.playbackRate === 1) {
        var step = time - last, elapsed = now - lastClock;
        if (step > 0 && step <= elapsed * 1.25 + SLACK) {  // as fast as the clock, give or take an update
          if (document.hidden) {
            hidden += step;
          } else if (silent()) {
            muted += step;
          } else {
            watched += step;
            if (last <= state.furthest + SLACK) { state.furthest = Math.max(state.furthest, time); }
          }
        }
      }
      last = time;
      lastClock = now;
      back();
      var duration = video.duration || watched;
      fields.watched.value = Math.min(watched, duration).toFixed(1);
      if (fields.hidden) { fields.hidden.value = hidden.toFixed(1); }
      if (fields.muted) { fields.muted.value = muted.toFixed(1); }
    }
    video.addEventListener("ratechange", function () {
      if (video.playbackRate !== 1) { video.playbackRate = 1; }
      if (video.defaultPlaybackRate !== 1) { video.defaultPlaybackRate = 1; }
    });
    function heard() {  // without sound where it is needed, the video waits for it
      if (silent() && !video.paused) {
        video.pause();
        made.say("The sound is off: press Unmute under the video to go on.");
      }
    }
    video.addEventListener("timeupdate", function () { count(); heard(); });
    video.addEventListener("seeking", back);
    video.addEventListener("seeked", function () { last = video.currentTime; lastClock = clock(); });
    video.addEventListener("play", function () {
      fields.plays.value = String(Number(fields.plays.value) + 1);
      last = video.currentTime;
      lastClock = clock();
      heard();
    });
    video.addEventListener("volumechange", function () { if (silent()) { heard(); } else { made.say(""); } });
    video.addEventListener("pause", count);
    video.addEventListener("ended", function () {
      count();
      if (state.furthest < (video.duration || 0) - 2 * SLACK) {  // reached by a jump, muted or hidden
        video.currentTime = state.furthest;
        made.say("Part of the video played while it could not be watched: please play the rest again.");
        return;
      }
      ended();
    });
  }

// geosketch's service worker: keeps the app's files so that, after one visit, the app starts
// with no network (at the outcrop). The build names the cache after its contents, so a new
// build replaces the old files at the next visit with a network.
const CACHE = "geosketch-BUILD_ID";
const FILES = ["./", "index.html", "geosketch_web.js", "geosketch_web_bg.wasm",
  "manifest.webmanifest", "icon.svg"];

self.addEventListener("install", (event) => {
  event.waitUntil(caches.open(CACHE).then((c) => c.addAll(FILES)).then(() => self.skipWaiting()));
});

self.addEventListener("activate", (event) => {
  event.waitUntil(caches.keys()
    .then((keys) => Promise.all(keys.filter((k) => k !== CACHE).map((k) => caches.delete(k))))
    .then(() => self.clients.claim()));
});

// The page and its files from the cache when they are there (they are the build's), anything
// else from the network.
self.addEventListener("fetch", (event) => {
  if (event.request.method !== "GET") return;
  event.respondWith(caches.match(event.request, { ignoreSearch: true })
    .then((hit) => hit || fetch(event.request)));
});

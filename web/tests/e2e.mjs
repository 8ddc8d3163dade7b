// The browser app, end to end, in headless Chromium (WebGPU on its software adapter):
// `geosketch web` serves web/dist on loopback; the page must draw the example scene (pixels
// of the block, not only a canvas), take a river drawn with pen pointer events that carry
// pressure and tilt, give the sketch back after a reload, save, open and export files (as
// downloads, and through the File System Access API), make a film, take a photo behind a section, join a
// scene shared over HTTPS, and start offline. Screenshots go to target/web-e2e/.
//
//   node web/tests/e2e.mjs      (after ./web/build and cargo build -p geosketch)
//
// GEOSKETCH_BIN names the geosketch program, CHROMIUM the browser.

import { execFileSync, spawn } from "node:child_process";
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const root = fileURLToPath(new URL("../..", import.meta.url));
const bin = process.env.GEOSKETCH_BIN ?? `${root}target/debug/geosketch`;
const shots = `${root}target/web-e2e`;
mkdirSync(shots, { recursive: true });

// Where the buttons are in a 1280 x 800 page (egui draws them; there is no DOM to query).
const NEW = [33, 28];
const NEW_DISCARD = [487, 426]; // the new sketch dialog's "Start anew"
const OPEN = [94, 28];
const SAVE_GSK = [171, 28];
const EXPORT_SVG = [367, 28];
const EXPORT_PNG = [471, 28];
// The PNG export dialog's width and height fields, and its "Export image".
const PNG_WIDTH = [540, 389];
const PNG_HEIGHT = [673, 389];
const PNG_EXPORT = [510, 471];
// "Export film" in the top bar, and its dialog's width, height, frames a second, seconds for
// each event and "Export film".
const EXPORT_FILM = [575, 28];
// "Import terrain", at the end of the browser's file buttons.
const IMPORT_TERRAIN = [752, 28];
// The View panel's *Export model* (beside *Staircase*), once the View tab is open.
const EXPORT_MODEL = [1049, 622];
const FILM_WIDTH = [466, 320];
const FILM_HEIGHT = [591, 320];
const FILM_FPS = [524, 457];
const FILM_EACH = [738, 457];
const FILM_EXPORT = [432, 541];
// The side panel's tabs, the View tab's "South face" and the open section's "Photo..." (the
// panel is wider on the View tab), and the tool rail's "Block" while a section is open.
const TAB_LAYERS = [914, 93];
const TAB_VIEW = [1056, 93];
const SOUTH_FACE = [929, 273];
const PHOTO = [919, 434];
const BLOCK = [51, 305];

const WIDTH = 1280;
const HEIGHT = 800;
// Software WebGPU draws slowly: generous waits, never a timing asserted.
const WAIT_MS = 180_000;

function fail(message) {
  console.error(`e2e: FAILED: ${message}`);
  process.exitCode = 1;
  throw new Error(message);
}

function serve() {
  const server = spawn(bin, ["web", "--listen", "127.0.0.1:0", "--dir", `${root}web/dist`], {
    stdio: ["ignore", "pipe", "inherit"],
  });
  const url = new Promise((resolve, reject) => {
    let seen = "";
    server.stdout.on("data", (chunk) => {
      seen += chunk;
      const m = seen.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) resolve(m[0]);
    });
    server.on("exit", (code) => reject(new Error(`geosketch web exited (${code}): ${seen}`)));
  });
  return { server, url };
}

// Pixel statistics of a screenshot over a rectangle, computed in the page (no image library
// needed here): how many pixels are "rock" (saturated earth colours the UI never uses), and
// the per-pixel difference against another screenshot.
async function stats(page, png, rect, other) {
  return page.evaluate(async ({ a, b, rect }) => {
    const load = async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = new OffscreenCanvas(img.width, img.height);
      const g = c.getContext("2d");
      g.drawImage(img, 0, 0);
      return g.getImageData(rect.x, rect.y, rect.w, rect.h).data;
    };
    const pa = await load(a);
    const pb = b ? await load(b) : null;
    let rock = 0;
    let changed = 0;
    const n = rect.w * rect.h;
    for (let i = 0; i < n * 4; i += 4) {
      const [r, g, bl] = [pa[i], pa[i + 1], pa[i + 2]];
      const max = Math.max(r, g, bl);
      const min = Math.min(r, g, bl);
      if (max - min > 40) rock += 1;
      if (pb) {
        const d = Math.abs(r - pb[i]) + Math.abs(g - pb[i + 1]) + Math.abs(bl - pb[i + 2]);
        if (d > 12) changed += 1;
      }
    }
    return { rock: rock / n, changed: changed / n };
  }, { a: png.toString("base64"), b: other ? other.toString("base64") : null, rect });
}

// `geosketch sync serve` sharing `scene` on loopback with a known pairing code, as a laptop
// shares with a class, with the browser app beside it over HTTPS (as on the network);
// resolves to the address of the page that joins.
function share(scene, code) {
  const host = spawn(bin, ["sync", "serve", scene, "--listen", "127.0.0.1:0", "--token", code,
    "--name", "laptop", "--page", "127.0.0.1:0", "--https"],
  { stdio: ["ignore", "pipe", "inherit"], env: { ...process.env, GEOSKETCH_DATA_DIR: `${shots}/host-data` } });
  const url = new Promise((resolve, reject) => {
    let seen = "";
    host.stdout.on("data", (chunk) => {
      seen += chunk;
      const m = seen.match(/page: (https:\/\/\S+)/);
      if (m) resolve(m[1]);
    });
    host.on("exit", (code) => reject(new Error(`geosketch sync serve exited (${code}): ${seen}`)));
  });
  return { host, url };
}

// How many events the scene file holds, as geosketch convert writes it out as JSON.
function eventsIn(scene) {
  const json = `${scene}.json`;
  execFileSync(bin, ["convert", scene, json]);
  return JSON.parse(readFileSync(json, "utf8")).events.length;
}

async function started(page) {
  await page.waitForFunction(
    () => window.geosketch && (window.geosketch.firstFrameAt || window.geosketch.error),
    null,
    { timeout: WAIT_MS, polling: 200 },
  );
  const g = await page.evaluate(() => window.geosketch);
  if (g.error) fail(`the page says: ${g.error}`);
  return g;
}

// Waits until the frame on screen answers the latest request and no new one has come for two
// seconds (a preview drawn coarse while the pen moves is refined once it stops).
async function settled(page) {
  const end = Date.now() + WAIT_MS;
  let last = -1;
  for (;;) {
    const [now, current] = await page.evaluate(
      () => [window.geosketch.framesShown ?? 0, window.geosketch.upToDate === 1]);
    if (now === last && current) return;
    if (Date.now() > end) fail("the view never settled");
    last = current ? now : -1;
    await page.waitForTimeout(2000);
  }
}

// Presses the button at `at`, which opens the browser's file picker, and gives it `file`.
// The pickers are taken by a listener set well before the press (one set with the press races
// Playwright's turning on of the interception, and a picker that opens before it is missed).
// A press that opened nothing is tried again, and said.
async function choose(page, choosers, at, file, what) {
  let chooser = null;
  for (let attempt = 1; attempt <= 3 && !chooser; attempt += 1) {
    await page.mouse.move(at[0], at[1]);
    await page.waitForTimeout(1000);
    await page.mouse.click(at[0], at[1]);
    const end = Date.now() + 20_000;
    while (choosers.length === 0 && Date.now() < end) await page.waitForTimeout(200);
    chooser = choosers.shift() ?? null;
    if (!chooser) {
      const why = await page.evaluate(() => [window.geosketch.pickersAsked ?? 0,
        window.geosketch.pickerActivation]);
      console.log(`e2e: press ${attempt} on ${what} showed no file picker (the app asked for ` +
        `${why[0]} so far; the browser's user activation when it last asked: ${why[1]})`);
    }
  }
  if (!chooser) {
    await page.screenshot({ path: `${shots}/no-picker.png` });
    fail(`${what} showed no file picker`);
  }
  await chooser.setFiles(file);
}

// The width and height of a PNG file, from its header.
function pngSize(file) {
  const b = readFileSync(file);
  if (b.toString("latin1", 1, 4) !== "PNG") fail(`${file} is not a PNG`);
  return [b.readUInt32BE(16), b.readUInt32BE(20)];
}

// The width, height and frame delays (hundredths of a second) of a GIF file, read from its
// blocks: the screen descriptor, then extensions (a graphic control extension holds the
// next frame's delay) and images, to the trailer.
function gifFrames(file) {
  const b = readFileSync(file);
  if (b.toString("latin1", 0, 3) !== "GIF") fail(`${file} is not a GIF`);
  const colours = (flags) => (flags & 0x80 ? 3 * (2 << (flags & 7)) : 0);
  const skipSubBlocks = (at) => {
    while (b[at] !== 0) at += b[at] + 1;
    return at + 1;
  };
  let at = 13 + colours(b[10]);
  let delay = 0;
  const delays = [];
  for (;;) {
    if (at >= b.length) fail(`${file} ends before its trailer`);
    const kind = b[at];
    if (kind === 0x3b) break;
    if (kind === 0x21) {
      if (b[at + 1] === 0xf9) delay = b.readUInt16LE(at + 4);
      at = skipSubBlocks(at + 2);
    } else if (kind === 0x2c) {
      delays.push(delay);
      at = skipSubBlocks(at + 10 + colours(b[at + 9]) + 1);
    } else {
      fail(`${file} has a block of unknown kind ${kind} at ${at}`);
    }
  }
  return { width: b.readUInt16LE(6), height: b.readUInt16LE(8), delays };
}

// Sets an egui number field at `at` to `value` (a press makes it a text field).
// Each key is given a frame of its own: software WebGPU makes frames slow.
async function typeNumber(page, at, value) {
  await page.mouse.click(at[0], at[1]);
  for (const key of ["Control+a", ...String(value), "Enter"]) {
    await page.waitForTimeout(500);
    await page.keyboard.press(key);
  }
  await page.waitForTimeout(500);
}

// Presses a button that opens a dialog once the view has settled, and gives the page time to
// draw the dialog: what is typed before a busy page shows it goes nowhere (a width typed 500 ms
// after the press was once lost so). The page notes no dialog, so this waits rather than asks.
async function openDialog(page, at) {
  await settled(page);
  await page.mouse.click(at[0], at[1]);
  await page.waitForTimeout(1500);
  await settled(page);
}

async function framesAfter(page, count) {
  await page.waitForFunction((n) => window.geosketch.framesShown > n, count, {
    timeout: WAIT_MS,
    polling: 200,
  });
}

// `count` + 1 points from `from` along `by`, swinging `swing` pixels across once, as a river
// is drawn.
function wavy(count, from, by, swing) {
  const points = [];
  for (let i = 0; i <= count; i += 1) {
    const t = i / count;
    points.push([from[0] + by[0] * t, from[1] + by[1] * t + swing * Math.sin(2 * Math.PI * t)]);
  }
  return points;
}

// A pen stroke as Chromium's input pipeline gets it from a tablet: pointer events of type
// "pen" with pressure rising and falling along the stroke, the pen tilted by `tilt` degrees
// ([x, y]).
async function penStroke(page, points, tilt = [0, 0]) {
  const cdp = await page.context().newCDPSession(page);
  const send = (type, [x, y], force) =>
    cdp.send("Input.dispatchMouseEvent", {
      type, x, y, button: "left", buttons: type === "mouseReleased" ? 0 : 1,
      clickCount: 1, pointerType: "pen", force, tiltX: tilt[0], tiltY: tilt[1],
    });
  await send("mousePressed", points[0], 0.3);
  for (let i = 1; i < points.length; i += 1) {
    const t = i / (points.length - 1);
    await send("mouseMoved", points[i], 0.3 + 0.6 * Math.sin(Math.PI * t));
    await page.waitForTimeout(8);
  }
  await send("mouseReleased", points[points.length - 1], 0);
  await cdp.detach();
}

const { server, url } = serve();
let browser;
try {
  const address = await url;
  console.log(`e2e: serving ${address}`);
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    args: [
      "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--enable-unsafe-webgpu",
      "--enable-features=Vulkan", "--use-vulkan=swiftshader", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run",
    ],
  });
  const context = await browser.newContext({ viewport: { width: WIDTH, height: HEIGHT } });
  // First as a browser without the File System Access API (Safari, Firefox, every tablet):
  // files are opened with a file input and saved as downloads. Chromium's own pickers are
  // put back, as stand-ins, further on.
  await context.addInitScript(() => {
    if (!window.fileSystemAccessStandIns) {
      window.showOpenFilePicker = undefined;
      window.showSaveFilePicker = undefined;
    }
  });
  const page = await context.newPage();
  page.on("console", (m) => { if (m.type() === "error") console.log(`page: ${m.text()}`); });
  const t0 = Date.now();
  await page.goto(address);
  const first = await started(page);
  const cost = await page.evaluate(() => [window.geosketch.firstEvaluateMs, window.geosketch.drawMs]);
  console.log(`e2e: the first frame: the scene evaluated and uploaded in ` +
    `${Number(cost[0]).toFixed(0)} ms on the page's thread; the last frame drawn and read ` +
    `back in ${Number(cost[1]).toFixed(0)} ms`);
  console.log(`e2e: module loaded ${first.loadedAt.toFixed(0)} ms, app started ` +
    `${first.startedAt ? first.startedAt.toFixed(0) : "?"} ms, first drawn frame (a quarter ` +
    `of the resolution) ${first.firstFrameAt.toFixed(0)} ms after the page opened ` +
    `(${Date.now() - t0} ms in all here)`);
  // Let the first frames settle (the view is redrawn at its whole resolution).
  await settled(page);
  const whole = await page.evaluate(() => window.geosketch.wholeFrameAt);
  console.log(`e2e: the first frame at the whole resolution came ${Number(whole).toFixed(0)} ms ` +
    `after the page opened`);

  // The block: the middle of the view, between the tool rail and the side panel.
  const view = { x: 200, y: 150, w: 650, h: 450 };
  const before = await page.screenshot({ path: `${shots}/1-example.png` });
  const shown = await stats(page, before, view);
  console.log(`e2e: rock-coloured pixels in the view: ${(100 * shown.rock).toFixed(1)} %`);
  if (shown.rock < 0.05) fail("the example scene is not drawn (the view has no rock colours)");

  // A river across the top of the block, drawn with the pen.
  const events = await page.evaluate(() => window.geosketch.events);
  const frames = await page.evaluate(() => window.geosketch.framesShown);
  const stroke = wavy(40, [240, 420], [380, 110], 25);
  await penStroke(page, stroke, [30, -20]);
  await page.waitForFunction((n) => window.geosketch.events > n, events, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("the pen stroke made no event"));
  await framesAfter(page, frames);
  await settled(page);
  const after = await page.screenshot({ path: `${shots}/2-river.png` });
  const around = { x: 230, y: 400, w: 420, h: 160 };
  const drawn = await stats(page, after, around, before);
  const [pen, tilt] = await page.evaluate(() => [window.geosketch.penSamples ?? 0,
    window.geosketch.penTiltDeg ?? 0]);
  console.log(`e2e: the stroke made event ${events + 1} from ${pen} pen samples with ` +
    `pressure, tilted up to ${tilt.toFixed(1)} degrees; pixels around the stroke changed: ` +
    `${(100 * drawn.changed).toFixed(1)} %`);
  if (pen < stroke.length / 2) fail("the pen's pressure did not reach the app");
  if (Math.abs(tilt - 30) > 1) fail(`the pen's tilt reached the app as ${tilt} degrees, not 30`);
  if (drawn.changed < 0.01) fail("the river does not show");

  // Kept in the browser at once: a reload right away gives it back.
  const kept = await page.evaluate(() => window.geosketch.events);
  await page.reload();
  await started(page);
  await settled(page);
  const again = await page.evaluate(() => window.geosketch.events);
  const reloaded = await page.screenshot({ path: `${shots}/3-reloaded.png` });
  const same = await stats(page, reloaded, view, after);
  console.log(`e2e: after a reload the scene has ${again} events (had ${kept}); ` +
    `pixels of the view that differ: ${(100 * same.changed).toFixed(1)} %`);
  if (again !== kept) fail(`the reload lost the sketch (${again} events, not ${kept})`);
  if (same.changed > 0.02) fail("the reloaded view differs from the view before the reload");

  // The page's database keeps it too: with local storage's copy gone (as for a sketch too
  // large for it), a reload gives it back from there.
  const stored = await page.evaluate(() => new Promise((resolve) => {
    const open = indexedDB.open("geosketch");
    open.onsuccess = () => {
      const get = open.result.transaction("sketches").objectStore("sketches").get("geosketch.autosave");
      get.onsuccess = () => resolve(get.result ? get.result.length : 0);
      get.onerror = () => resolve(0);
    };
    open.onerror = () => resolve(0);
  }));
  await page.evaluate(() => localStorage.removeItem("geosketch.autosave"));
  await page.reload();
  await started(page);
  await settled(page);
  const fromDatabase = await page.evaluate(() => window.geosketch.events);
  console.log(`e2e: the page's database holds the sketch (${stored} bytes); from it alone, ` +
    `a reload gives ${fromDatabase} events`);
  if (fromDatabase !== kept) fail(`from the database, the sketch has ${fromDatabase} events, not ${kept}`);

  // Files: the scene saved as a download is a real scene file; after a new sketch, opening
  // it with the file picker gives the river back.
  const [download] = await Promise.all([
    page.waitForEvent("download"),
    page.mouse.click(SAVE_GSK[0], SAVE_GSK[1]),
  ]);
  const saved = `${shots}/${download.suggestedFilename()}`;
  await download.saveAs(saved);
  const inspected = JSON.parse(execFileSync(bin, ["inspect", saved], { encoding: "utf8" }));
  console.log(`e2e: downloaded ${download.suggestedFilename()}: geosketch inspect reads ` +
    `${inspected.layers.length} layers`);
  // The block's south face as an SVG figure, a download too: well-formed to the browser's
  // own XML reader, with the layers drawn.
  const [figure] = await Promise.all([
    page.waitForEvent("download"),
    page.mouse.click(EXPORT_SVG[0], EXPORT_SVG[1]),
  ]);
  const figureFile = `${shots}/${figure.suggestedFilename()}`;
  await figure.saveAs(figureFile);
  const svg = readFileSync(figureFile, "utf8");
  const read = await page.evaluate((text) => {
    const doc = new DOMParser().parseFromString(text, "image/svg+xml");
    return {
      broken: doc.getElementsByTagName("parsererror").length > 0,
      root: doc.documentElement.nodeName,
      paths: doc.getElementsByTagName("path").length,
    };
  }, svg);
  console.log(`e2e: exported ${figure.suggestedFilename()}: ${svg.length} bytes, ` +
    `<${read.root}> with ${read.paths} paths`);
  if (read.broken || read.root !== "svg" || read.paths === 0) {
    fail("the exported figure is not an SVG with the layers drawn");
  }
  await page.mouse.click(NEW[0], NEW[1]);
  await page.waitForTimeout(500);
  await page.screenshot({ path: `${shots}/5-new.png` });
  await page.mouse.click(NEW_DISCARD[0], NEW_DISCARD[1]);
  await page.waitForFunction(() => window.geosketch.events === 0, null, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("New did not start an empty sketch"));
  await settled(page);
  const choosers = [];
  page.on("filechooser", (c) => choosers.push(c));
  await page.waitForTimeout(1000);
  await choose(page, choosers, OPEN, saved, "Open");
  await page.waitForFunction((n) => window.geosketch.events === n, kept, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("the downloaded file did not open"));
  await settled(page);
  const opened = await page.screenshot({ path: `${shots}/6-opened.png` });
  const reopened = await stats(page, opened, view, reloaded);
  console.log(`e2e: opened it again: ${kept} events; pixels of the view that differ from ` +
    `before: ${(100 * reopened.changed).toFixed(1)} %`);
  if (reopened.changed > 0.02) fail("the opened file does not show the sketch it saved");

  // The view as a PNG, drawn tile by tile between the browser's frames and downloaded, at
  // the size asked for in the export dialog (small: the software GPU is slow).
  await openDialog(page, EXPORT_PNG);
  await typeNumber(page, PNG_WIDTH, 480);
  await typeNumber(page, PNG_HEIGHT, 340);
  await page.screenshot({ path: `${shots}/9-export-dialog.png` });
  const [picture] = await Promise.all([
    page.waitForEvent("download", { timeout: WAIT_MS }),
    page.mouse.click(PNG_EXPORT[0], PNG_EXPORT[1]),
  ]);
  const pictureFile = `${shots}/${picture.suggestedFilename()}`;
  await picture.saveAs(pictureFile);
  const size = pngSize(pictureFile);
  const pictured = await stats(page, readFileSync(pictureFile), { x: 0, y: 0, w: size[0], h: size[1] });
  const exportMs = await page.evaluate(() => window.geosketch.exportMs);
  console.log(`e2e: exported ${picture.suggestedFilename()}: ${size[0]} x ${size[1]} pixels, ` +
    `${(100 * pictured.rock).toFixed(1)} % rock-coloured, drawn in ${Number(exportMs).toFixed(0)} ms`);
  if (size[0] !== 480 || size[1] !== 340) fail(`the PNG is ${size[0]} x ${size[1]}, not 480 x 340`);
  if (pictured.rock < 0.05) fail("the exported PNG shows no block");

  // A film of the history, made a frame at a time between the page's frames and downloaded:
  // an animated GIF of the size asked for, with a frame for each event at 2 frames a second
  // and half a second an event, one for the whole, and the whole held 2 s.
  const eventsNow = await page.evaluate(() => window.geosketch.events);
  await openDialog(page, EXPORT_FILM);
  await typeNumber(page, FILM_WIDTH, 320);
  await typeNumber(page, FILM_HEIGHT, 200);
  await typeNumber(page, FILM_FPS, 2);
  await typeNumber(page, FILM_EACH, 0.5);
  await page.screenshot({ path: `${shots}/9-film-dialog.png` });
  const filmStart = Date.now();
  const [film] = await Promise.all([
    page.waitForEvent("download", { timeout: WAIT_MS }),
    page.mouse.click(FILM_EXPORT[0], FILM_EXPORT[1]),
  ]);
  const filmFile = `${shots}/${film.suggestedFilename()}`;
  await film.saveAs(filmFile);
  const filmed = gifFrames(filmFile);
  console.log(`e2e: exported ${film.suggestedFilename()}: ${filmed.width} x ${filmed.height} ` +
    `pixels, ${filmed.delays.length} frames for ${eventsNow} events, made in ` +
    `${Date.now() - filmStart} ms`);
  if (filmed.width !== 320 || filmed.height !== 200) {
    fail(`the film is ${filmed.width} x ${filmed.height}, not 320 x 200`);
  }
  if (filmed.delays.length !== eventsNow + 5) {
    fail(`the film has ${filmed.delays.length} frames, not ${eventsNow + 5}`);
  }
  if (filmed.delays.some((d) => d !== 50)) fail(`the film's delays are ${filmed.delays}`);

  // A photo of the outcrop behind the south face, from the device's files (a tablet offers
  // its camera there too).
  await page.mouse.click(TAB_VIEW[0], TAB_VIEW[1]);
  await settled(page);
  await page.mouse.click(SOUTH_FACE[0], SOUTH_FACE[1]);
  await page.waitForFunction(() => window.geosketch.sectionOpen === 1, null, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("South face opened no section"));
  await settled(page);
  await choose(page, choosers, PHOTO, `${shots}/1-example.png`, "Photo...");
  await page.waitForFunction(() => window.geosketch.photos === 1, null, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("the photo was not put behind the section"));
  await settled(page);
  await page.screenshot({ path: `${shots}/10-photo.png` });
  console.log("e2e: a photo picked on the device stands behind the south face");
  await page.mouse.click(BLOCK[0], BLOCK[1]);
  await page.waitForFunction(() => window.geosketch.sectionOpen === 0, null, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("Block did not close the section"));
  await settled(page);
  await page.mouse.click(TAB_LAYERS[0], TAB_LAYERS[1]);
  await settled(page);

  // Where the browser has the File System Access API, a save asks for a file once and then
  // writes to it again, and a file opened through it is written back. Its pickers are played
  // by stand-ins that give files of the page's private file system (real handles, written by
  // the browser), as the pickers would give the files a person chooses.
  await page.evaluate(() => {
    window.fileSystemAccessStandIns = { saves: 0, opens: 0 };
    const file = async (create) => (await navigator.storage.getDirectory())
      .getFileHandle("on-this-device.gsk", { create });
    window.showSaveFilePicker = async (options) => {
      window.fileSystemAccessStandIns.saves += 1;
      window.fileSystemAccessStandIns.suggested = options.suggestedName;
      return file(true);
    };
    window.showOpenFilePicker = async () => {
      window.fileSystemAccessStandIns.opens += 1;
      return [await file(false)];
    };
  });
  const onDevice = `${shots}/on-this-device.gsk`;
  const fileOnDevice = async (previous) => {
    const end = Date.now() + WAIT_MS;
    for (;;) {
      const bytes = await page.evaluate(async () => {
        try {
          const h = await (await navigator.storage.getDirectory()).getFileHandle("on-this-device.gsk");
          return Array.from(new Uint8Array(await (await h.getFile()).arrayBuffer()));
        } catch { return []; }
      });
      const b = Buffer.from(bytes);
      if (b.length > 0 && (!previous || !b.equals(previous))) {
        writeFileSync(onDevice, b);
        return b;
      }
      if (Date.now() > end) fail("the save wrote nothing to the device's file");
      await page.waitForTimeout(300);
    }
  };
  const withPhoto = await page.evaluate(() => window.geosketch.events);
  await page.mouse.click(SAVE_GSK[0], SAVE_GSK[1]);
  const firstBytes = await fileOnDevice(null);
  const firstEvents = eventsIn(onDevice);
  await penStroke(page, wavy(30, [350, 340], [350, 60], 20));
  await page.waitForFunction((n) => window.geosketch.events > n, withPhoto, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("the pen stroke made no event"));
  await settled(page);
  await page.mouse.click(SAVE_GSK[0], SAVE_GSK[1]);
  await fileOnDevice(firstBytes);
  const secondEvents = eventsIn(onDevice);
  const standIns = await page.evaluate(() => window.fileSystemAccessStandIns);
  await page.screenshot({ path: `${shots}/11-saved-to-file.png` });
  console.log(`e2e: with the File System Access API, the first save asked for a file ` +
    `(suggesting ${standIns.suggested}) and wrote ${firstEvents} events; after a stroke the ` +
    `second wrote ${secondEvents} to the same file; the save picker was asked ${standIns.saves} times`);
  if (firstEvents !== withPhoto || secondEvents !== withPhoto + 1) {
    fail(`the device's file has ${firstEvents}, then ${secondEvents} events`);
  }
  if (standIns.saves !== 1) fail("the second save asked for a file again");
  // Saved to its file, the sketch has no changes to lose: New does not ask.
  await page.mouse.click(NEW[0], NEW[1]);
  await page.waitForFunction(() => window.geosketch.events === 0, null, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("New, with the sketch saved to its file, did not start an empty sketch at once"));
  await page.mouse.click(OPEN[0], OPEN[1]);
  await page.waitForFunction((n) => window.geosketch.events === n, secondEvents, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("the device's file did not open through the File System Access API"));
  const latest = secondEvents;
  console.log(`e2e: opened through the File System Access API: ${latest} events`);

  // Joined: a page opened at the address a sharing device gives (its invitation in the
  // fragment), over HTTPS from the sharing device itself, joins that scene through the page's
  // own server (wss://…/sync), in a browser of its own (its own storage), and its edits reach
  // the sharing device's file. The browser accepts the machine's certificate as a tablet does
  // when it is told to once.
  const sharedFile = `${shots}/shared.gsk`;
  copyFileSync(saved, sharedFile);
  const hosted = eventsIn(sharedFile);
  const { host, url: pageUrl } = share(sharedFile, "4821-0937");
  try {
    const joining = await pageUrl;
    const tablet = await (await browser.newContext({
      viewport: { width: WIDTH, height: HEIGHT }, ignoreHTTPSErrors: true,
    })).newPage();
    tablet.on("console", (m) => {
      if (m.type() === "error" || m.text().startsWith("geosketch sync:")) console.log(`tablet: ${m.text()}`);
    });
    await tablet.goto(joining);
    if (!await tablet.evaluate(() => window.isSecureContext)) fail("the HTTPS page is not a secure context");
    await started(tablet);
    await tablet.waitForFunction((n) => window.geosketch.joined === 1 && window.geosketch.events === n,
      hosted, { timeout: WAIT_MS, polling: 200 })
      .catch(async () => {
        await tablet.screenshot({ path: `${shots}/7-not-joined.png` });
        fail("the page opened with an invitation did not join the shared scene");
      });
    await settled(tablet);
    await tablet.screenshot({ path: `${shots}/7-joined.png` });
    const worker = await tablet.evaluate(async () => {
      const r = await navigator.serviceWorker.getRegistration();
      return r ? (r.active ? "active" : "registered") : "none";
    });
    console.log(`e2e: the HTTPS page, its certificate accepted by exception: service worker ${worker}`);
    console.log(`e2e: a second browser opened the page with the invitation and joined the ` +
      `scene shared at ${joining}: ${hosted} events`);
    await penStroke(tablet, wavy(30, [560, 330], [260, 70], 15));
    await tablet.waitForFunction((n) => window.geosketch.events > n, hosted, {
      timeout: WAIT_MS, polling: 200,
    }).catch(() => fail("the pen stroke on the joined page made no event"));
    const end = Date.now() + 30_000;
    let there = hosted;
    while (there === hosted && Date.now() < end) {
      await tablet.waitForTimeout(300);
      there = eventsIn(sharedFile);
    }
    await settled(tablet);
    await tablet.screenshot({ path: `${shots}/8-joined-stroke.png` });
    console.log(`e2e: the joined page's stroke reached the sharing device: its file has ` +
      `${there} events (had ${hosted})`);
    if (there !== hosted + 1) fail(`the sharing device's file has ${there} events, not ${hosted + 1}`);
    await tablet.context().close();
  } finally {
    host.kill();
  }

  // Offline: with the server gone, the service worker's copy of the app starts it again.
  await page.evaluate(async () => { await navigator.serviceWorker.ready; });
  server.kill();
  await new Promise((resolve) => server.once("exit", resolve));
  await page.reload();
  await started(page);
  await settled(page);
  const offline = await page.evaluate(() => window.geosketch.events);
  await page.screenshot({ path: `${shots}/4-offline.png` });
  console.log(`e2e: with the server stopped the app started from its offline copy, ` +
    `with ${offline} events`);
  if (offline !== latest) fail(`offline, the sketch has ${offline} events, not ${latest}`);
  // A digital elevation model from the device's files becomes the ground: a new first event
  // under everything sketched (last, as it changes the box and so the view).
  const beforeTerrain = await page.evaluate(() => window.geosketch.events);
  await choose(page, choosers, IMPORT_TERRAIN, `${root}assets/scenes/valley.asc`, "Import terrain");
  await page.waitForFunction((n) => window.geosketch.events === n + 1, beforeTerrain, {
    timeout: WAIT_MS, polling: 200,
  }).catch(() => fail("the elevation model did not become the ground"));
  await settled(page);
  await page.screenshot({ path: `${shots}/10-terrain.png` });
  console.log(`e2e: valley.asc picked on the device is the ground under the ${beforeTerrain} events`);
  // The model for other 3D tools, downloaded as a glTF binary: its header, and a mesh for
  // each layer in its JSON.
  await page.mouse.click(TAB_VIEW[0], TAB_VIEW[1]);
  await settled(page);
  await page.screenshot({ path: `${shots}/11-view-panel.png` });
  const [model] = await Promise.all([
    page.waitForEvent("download", { timeout: WAIT_MS }),
    page.mouse.click(EXPORT_MODEL[0], EXPORT_MODEL[1]),
  ]).catch(() => fail("Export model offered no download"));
  const modelFile = `${shots}/${model.suggestedFilename()}`;
  await model.saveAs(modelFile);
  const glb = readFileSync(modelFile);
  if (glb.toString("latin1", 0, 4) !== "glTF" || glb.readUInt32LE(8) !== glb.length) {
    fail("the downloaded model is not a glTF binary");
  }
  const gltfJson = JSON.parse(glb.toString("utf8", 20, 20 + glb.readUInt32LE(12)));
  console.log(`e2e: exported ${model.suggestedFilename()}: ${glb.length} bytes, ` +
    `${gltfJson.meshes.length} meshes, ${(gltfJson.images || []).length} pattern textures`);
  if (gltfJson.meshes.length < beforeTerrain + 1) fail("the model lacks layers");
  const last = await page.evaluate(() => [window.geosketch.evaluateMs, window.geosketch.drawMs]);
  console.log(`e2e: the settled view's last frame: evaluated in ${Number(last[0]).toFixed(0)} ms, ` +
    `drawn and read back in ${Number(last[1]).toFixed(0)} ms`);
  console.log(`e2e: passed; screenshots in ${shots}`);
} finally {
  if (browser) await browser.close();
  server.kill();
}

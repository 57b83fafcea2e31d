// Renders Studio's <App> the way packages/studio-web's Root does, with an in-memory app
// configuration and layout storage (a fresh profile on every page load).
(async function main() {
  const S = window;
  const h = React.createElement;

  class MemoryAppConfiguration {
    constructor(defaults) {
      this.values = new Map(Object.entries(defaults));
      this.listeners = new Map();
    }
    get(key) {
      return this.values.get(key);
    }
    async set(key, value) {
      this.values.set(key, value);
      for (const cb of this.listeners.get(key) ?? []) cb(value);
    }
    addChangeListener(key, cb) {
      if (!this.listeners.has(key)) this.listeners.set(key, new Set());
      this.listeners.get(key).add(cb);
    }
    removeChangeListener(key, cb) {
      this.listeners.get(key)?.delete(cb);
    }
  }

  class MemoryLayoutStorage {
    constructor() {
      this.spaces = new Map();
    }
    space(ns) {
      if (!this.spaces.has(ns)) this.spaces.set(ns, new Map());
      return this.spaces.get(ns);
    }
    async list(ns) {
      return [...this.space(ns).values()];
    }
    async get(ns, id) {
      return this.space(ns).get(id);
    }
    async put(ns, layout) {
      this.space(ns).set(layout.id, layout);
      return layout;
    }
    async delete(ns, id) {
      this.space(ns).delete(id);
    }
    async importLayouts({ fromNamespace, toNamespace }) {
      for (const layout of await this.list(fromNamespace)) await this.put(toNamespace, layout);
    }
  }

  // Studio opens files with the File System Access picker (window.showOpenFilePicker), which
  // a headless browser cannot show and Playwright cannot answer. Here it is answered with an
  // <input type="file"> (which Playwright's file chooser drives); Studio's own code then
  // reads the chosen File exactly as it reads a picked one (fileHandle.getFile()).
  class PickedFile {
    // A FileSystemFileHandle's read side; methods on the prototype so that Studio can keep
    // the handle in its recent-files store (IndexedDB clones own properties only).
    constructor(file) {
      this.kind = "file";
      this.name = file.name;
      this.file = file;
    }
    async getFile() {
      return this.file;
    }
    async queryPermission() {
      return "granted";
    }
    async requestPermission() {
      return "granted";
    }
  }
  window.showOpenFilePicker = (options) =>
    new Promise((resolve, reject) => {
      const input = document.createElement("input");
      input.type = "file";
      input.multiple = Boolean(options?.multiple);
      input.accept = (options?.types ?? []).flatMap((t) => Object.values(t.accept ?? {}).flat()).join(",");
      input.style.display = "none";
      input.addEventListener("change", () => {
        console.debug(`file picker: ${input.files.length} file(s)`);
        resolve([...input.files].map((file) => new PickedFile(file)));
        input.remove();
      });
      input.addEventListener("cancel", () => {
        const err = new Error("The user aborted a request.");
        err.name = "AbortError";
        reject(err);
        input.remove();
      });
      document.body.appendChild(input);
      input.click();
    });

  S.installDevtoolsFormatters();
  S.overwriteFetch();
  await S.waitForFonts();
  await S.initI18n();

  const appConfiguration = new MemoryAppConfiguration({
    [S.AppSetting.SHOW_DEBUG_PANELS]: false,
    [S.AppSetting.TELEMETRY_ENABLED]: false,
    [S.AppSetting.CRASH_REPORTING_ENABLED]: false,
    [S.AppSetting.UPDATES_ENABLED]: false,
    [S.AppSetting.LAUNCH_PREFERENCE]: "web",
    [S.AppSetting.HIDE_SIGN_IN_PROMPT]: true,
    [S.AppSetting.COLOR_SCHEME]: "light",
  });
  const dataSources = [
    new S.FoxgloveWebSocketDataSourceFactory(),
    new S.McapLocalDataSourceFactory(),
    new S.RemoteDataSourceFactory(),
  ];
  ReactDOM.render(
    h(S.App, {
      deepLinks: [window.location.href],
      dataSources,
      appConfiguration,
      layoutStorage: new MemoryLayoutStorage(),
      extensionLoaders: [],
      enableGlobalCss: true,
      enableLaunchPreferenceScreen: false,
    }),
    document.getElementById("root"),
  );
  console.debug("App rendered");
})().catch((err) => console.error("host failed:", err));

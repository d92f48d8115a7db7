// Screenshots of web pages in headless Chromium, driven by playwright-core (npm) against Debian's chromium.
//   NODE_PATH=<folder holding node_modules/playwright-core> node screens.cjs shots.json
// shots.json: [{"url": ..., "path": ..., "width": 1600, "height": 1000, "wait_for": text, "wait_ms": 8000,
//               "click_selector": [css, ...], "click": [text, ...]}]: after loading, wait for `wait_for` to show,
//               then wait_ms; click the first css selector that matches, then each text
const { chromium } = require("playwright-core");
const fs = require("fs");

(async () => {
  const shots = JSON.parse(fs.readFileSync(process.argv[2], "utf8"));
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--no-first-run"],
  });
  for (const shot of shots) {
    const page = await browser.newPage({ viewport: { width: shot.width || 1600, height: shot.height || 1000 } });
    await page.goto(shot.url, { waitUntil: "load", timeout: 300000 });
    if (shot.wait_for) await page.getByText(shot.wait_for).first().waitFor({ timeout: 300000 });
    await page.waitForTimeout(shot.wait_ms || 8000);
    for (const selector of shot.click_selector || []) {  // the first that matches is clicked
      const found = page.locator(selector).first();
      if (await found.count()) {
        await found.click({ timeout: 60000 });
        console.log(`clicked ${selector}`);
        await page.waitForTimeout(shot.wait_ms || 8000);
        break;
      }
    }
    for (const text of shot.click || []) {
      await page.getByText(text, { exact: true }).first().click({ timeout: 60000 });
      await page.waitForTimeout(shot.wait_ms || 8000);
    }
    await page.screenshot({ path: shot.path, fullPage: !!shot.full_page });
    console.log(`${shot.path}: ${shot.url}`);
    await page.close();
  }
  await browser.close();
})().catch((error) => { console.error(error); process.exit(1); });

// The real affordd and affordctl for the console tests: a server on loopback with a temporary
// database, the console on a port of its own, admin and robot tokens.
import {spawn, spawnSync} from 'node:child_process';
import {createHash} from 'node:crypto';
import {mkdtempSync, rmSync, writeFileSync} from 'node:fs';
import {tmpdir} from 'node:os';
import {join} from 'node:path';
import {createInterface} from 'node:readline';

// The waits here are for a plain build; a sanitizer build runs many times slower and multiplies
// them (tests/CMakeLists.txt sets the factor, tests/testing/time_scale.h says why).
const TIME_SCALE = Number(process.env.AFFORD_TEST_TIME_SCALE || 1);
export function scaled(milliseconds) {
  return milliseconds * TIME_SCALE;
}

export const ADMIN_TOKEN = 'console-test-admin-token';
export const ROBOT_TOKEN = 'console-test-robot-token';

const sha256 = (text) => createHash('sha256').update(text).digest('hex');

export async function startAffordd(flags = []) {
  const dir = mkdtempSync(join(tmpdir(), 'afford_console_'));
  const tokens = join(dir, 'tokens');
  writeFileSync(tokens, `admin ${sha256(ADMIN_TOKEN)}\nrobot ${sha256(ROBOT_TOKEN)}\n`);
  const child = spawn(process.env.AFFORDD, ['--listen', '127.0.0.1:0', '--db', join(dir, 'models.db'),
                                            '--console', '127.0.0.1:0', '--tokens', tokens, ...flags],
                      {stdio: ['ignore', 'pipe', 'pipe']});
  let stderr = '';
  child.stderr.on('data', (chunk) => { stderr += chunk; });
  const lines = createInterface({input: child.stdout});
  const found = {};
  await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`affordd did not start: ${stderr}`)), scaled(30000));
    lines.on('line', (line) => {
      const listening = line.match(/^affordd listening on (\S+)$/);
      const console = line.match(/^affordd console on (http:\/\/\S+\/)$/);
      if (listening) found.address = listening[1];
      if (console) found.console = console[1];
      if (found.address && found.console) {
        clearTimeout(timer);
        resolve();
      }
    });
    child.on('exit', (code) => reject(new Error(`affordd exited ${code}: ${stderr}`)));
  });
  return {
    ...found, dir,
    stderr: () => stderr,
    // affordctl with the admin token from the environment; its JSON output parsed.
    ctl(args, {json = true, timeout = scaled(300000)} = {}) {
      const result = spawnSync(process.env.AFFORDCTL,
                               ['--server', found.address, ...(json ? ['--json'] : []), ...args],
                               {env: {...process.env, AFFORD_TOKEN: ADMIN_TOKEN}, encoding: 'utf8', timeout,
                                maxBuffer: 256 << 20});
      if (result.status !== 0) {
        throw new Error(`affordctl ${args.join(' ')} exited ${result.status ?? result.error}: ${result.stderr.slice(-2000)}`);
      }
      return json ? JSON.parse(result.stdout) : result.stdout;
    },
    async stop() {
      lines.close();
      if (child.exitCode === null) {
        const exited = new Promise((resolve) => child.on('exit', resolve));
        child.kill('SIGTERM');
        await exited;
      }
      rmSync(dir, {recursive: true, force: true});
    },
  };
}

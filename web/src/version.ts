// Raystream's version and the protocol version, from version.json at the repository root
// (vite.config.ts defines them at build time; the server's CMake reads the same file).
declare const __RAYSTREAM_VERSION__: string;
declare const __RAYSTREAM_PROTOCOL__: number;

export const kVersion: string = __RAYSTREAM_VERSION__;
export const kProtocol: number = __RAYSTREAM_PROTOCOL__;

/** The page's about line: the client's version and protocol, and the server's once known. */
export function aboutLine(server?: string, serverProtocol?: number): string {
  const client = `Raystream ${kVersion} (protocol ${kProtocol})`;
  if (!server) return client;
  return `${client} · server ${server}${serverProtocol !== undefined ? ` (protocol ${serverProtocol})` : ''}`;
}

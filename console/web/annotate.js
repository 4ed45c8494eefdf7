// Placeholder replaced below.
export async function render(root) { root.append('annotation'); }

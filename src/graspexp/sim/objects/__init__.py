"""Objects: a type is what can be loaded (geometry, mass, friction, how it rests, its surfaces), an instance a body of
a type in one world, and a library the types an object option names (one, or a set of many). The registry imports
each module here; a new object type is a module of its own implementing `ObjectType`."""
